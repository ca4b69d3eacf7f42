#include "hipode/task_model.hpp"

#include <vector>

namespace hipode::augment {

TrueModel task_true_model(const tasks::Task& task) {
  const tasks::TaskFacts facts = task.facts();
  const int nq = task.nq(), nv = task.nv(), nu = task.action_dim();
  TrueModel m;
  auto healthy = [facts, nq, nv](const float* obs) {
    std::vector<double> qpos(nq, 0.0), qvel(nv);
    for (int i = 1; i < nq; ++i) qpos[i] = obs[i - 1];
    for (int i = 0; i < nv; ++i) qvel[i] = obs[nq - 1 + i];
    return tasks::is_healthy(facts, qpos, qvel);
  };
  m.terminal = [facts, healthy](const float* next_obs) {
    return facts.terminate_when_unhealthy && !healthy(next_obs);
  };
  m.reward = [facts, healthy, nq, nu](const float*, const float* a, const float* next_obs) {
    double ctrl = 0;
    for (int i = 0; i < nu; ++i) ctrl += double(a[i]) * a[i];
    const double forward = facts.forward_reward_weight * next_obs[nq - 1];  // observed x velocity
    const double alive = (facts.terminate_when_unhealthy || healthy(next_obs)) ? facts.healthy_reward : 0.0;
    return static_cast<float>(forward + alive - facts.ctrl_cost_weight * ctrl);
  };
  return m;
}

}  // namespace hipode::augment
