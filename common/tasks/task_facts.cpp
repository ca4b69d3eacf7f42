// The facts of each task, from Gymnasium's v4 definitions (see /work/shared/docs/tasks-and-datasets.md).
#include "tasks/task.hpp"

#include <algorithm>
#include <cctype>
#include <stdexcept>

namespace hipode::tasks {
namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();

TaskFacts make_hopper() {
  TaskFacts f{};
  f.id = TaskId::kHopper;
  f.name = "hopper";
  f.model_file = "hopper.xml";
  f.observation_dim = 11;
  f.action_dim = 3;
  f.frame_skip = 4;
  f.max_episode_steps = 1000;
  f.forward_reward_weight = 1.0;
  f.ctrl_cost_weight = 1e-3;
  f.healthy_reward = 1.0;
  f.terminate_when_unhealthy = true;
  f.healthy_z = {0.7, kInf};
  f.healthy_angle = {-0.2, 0.2};
  f.healthy_state = {-100.0, 100.0};
  f.qpos_noise_scale = 5e-3;
  f.qvel_noise_scale = 5e-3;
  f.qvel_noise = NoiseKind::kUniform;
  f.observation_velocity_clip = 10.0;
  return f;
}

TaskFacts make_halfcheetah() {
  TaskFacts f{};
  f.id = TaskId::kHalfCheetah;
  f.name = "halfcheetah";
  f.model_file = "halfcheetah.xml";
  f.observation_dim = 17;
  f.action_dim = 6;
  f.frame_skip = 5;
  f.max_episode_steps = 1000;
  f.forward_reward_weight = 1.0;
  f.ctrl_cost_weight = 0.1;
  f.healthy_reward = 0.0;
  f.terminate_when_unhealthy = false;
  f.qpos_noise_scale = 0.1;
  f.qvel_noise_scale = 0.1;
  f.qvel_noise = NoiseKind::kNormal;
  f.observation_velocity_clip = kInf;
  return f;
}

TaskFacts make_walker2d() {
  TaskFacts f{};
  f.id = TaskId::kWalker2d;
  f.name = "walker2d";
  f.model_file = "walker2d.xml";
  f.observation_dim = 17;
  f.action_dim = 6;
  f.frame_skip = 4;
  f.max_episode_steps = 1000;
  f.forward_reward_weight = 1.0;
  f.ctrl_cost_weight = 1e-3;
  f.healthy_reward = 1.0;
  f.terminate_when_unhealthy = true;
  f.healthy_z = {0.8, 2.0};
  f.healthy_angle = {-1.0, 1.0};
  f.qpos_noise_scale = 5e-3;
  f.qvel_noise_scale = 5e-3;
  f.qvel_noise = NoiseKind::kUniform;
  f.observation_velocity_clip = 10.0;
  return f;
}

std::string normalized(std::string_view name) {
  std::string out;
  for (char c : name) {
    if (c == '_' || c == '-') continue;
    out.push_back(static_cast<char>(std::tolower(static_cast<unsigned char>(c))));
  }
  // Drop a Gym version suffix such as "v4".
  if (out.size() > 2 && out[out.size() - 2] == 'v' && std::isdigit(static_cast<unsigned char>(out.back())))
    out.resize(out.size() - 2);
  return out;
}

}  // namespace

const TaskFacts& task_facts(TaskId id) {
  static const TaskFacts hopper = make_hopper();
  static const TaskFacts halfcheetah = make_halfcheetah();
  static const TaskFacts walker2d = make_walker2d();
  switch (id) {
    case TaskId::kHopper: return hopper;
    case TaskId::kHalfCheetah: return halfcheetah;
    case TaskId::kWalker2d: return walker2d;
  }
  throw std::invalid_argument("task_facts: unknown TaskId");
}

TaskId parse_task_id(std::string_view name) {
  const std::string key = normalized(name);
  if (key == "hopper") return TaskId::kHopper;
  if (key == "halfcheetah") return TaskId::kHalfCheetah;
  if (key == "walker2d" || key == "walker") return TaskId::kWalker2d;
  throw std::invalid_argument("unknown task '" + std::string(name) +
                              "' (expected hopper, halfcheetah or walker2d)");
}

std::vector<TaskId> all_task_ids() { return {TaskId::kHopper, TaskId::kHalfCheetah, TaskId::kWalker2d}; }

ReferenceReturns d4rl_reference_returns(TaskId id) {
  switch (id) {
    case TaskId::kHopper: return {-20.272305, 3234.3};
    case TaskId::kHalfCheetah: return {-280.178953, 12135.0};
    case TaskId::kWalker2d: return {1.629008, 4592.3};
  }
  throw std::invalid_argument("d4rl_reference_returns: unknown task id");
}

double d4rl_normalized_score(TaskId id, double episode_return) {
  const ReferenceReturns r = d4rl_reference_returns(id);
  return 100.0 * (episode_return - r.random) / (r.expert - r.random);
}

}  // namespace hipode::tasks
