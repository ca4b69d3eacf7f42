#include "nn/learners/environment.hpp"

#include <algorithm>
#include <cmath>
#include <vector>

#include "nn/rng.hpp"

namespace hipode::nn {

EvalResult evaluate_policy(Learner& policy, OnlineEnv& env, int episodes, std::uint64_t seed) {
  const int od = env.obs_dim(), ad = env.act_dim();
  Matrix obs(od, 1), action(ad, 1);
  std::vector<float> next(od);
  std::vector<double> returns;
  double length_sum = 0;
  for (int e = 0; e < episodes; ++e) {
    env.reset(evaluation_seed(seed, e), {obs.data(), static_cast<std::size_t>(od)});
    double episode_return = 0;
    for (;;) {
      policy.act(obs, action);
      const EnvStep r = env.step({action.data(), static_cast<std::size_t>(ad)}, next);
      episode_return += r.reward;
      length_sum += 1;
      std::copy(next.begin(), next.end(), obs.data());
      if (r.terminated || r.truncated) break;
    }
    returns.push_back(episode_return);
  }
  EvalResult result;
  result.episodes = episodes;
  if (episodes == 0) return result;
  for (double r : returns) result.return_mean += r / episodes;
  for (double r : returns) result.return_std += (r - result.return_mean) * (r - result.return_mean) / episodes;
  result.return_std = std::sqrt(result.return_std);
  result.length_mean = length_sum / episodes;
  return result;
}

}  // namespace hipode::nn
