#pragma once
// Locomotion tasks with Gymnasium v4 semantics over MuJoCo 2.2.
//
// A task is described once and instantiated per episode, as MuJoCo splits model and data:
//   Task     the facts (reward weights, health rule, noise, limits) and the compiled mjModel;
//            immutable, shared by every episode and thread (std::shared_ptr<const Task>).
//   Episode  one mjData, the reset RNG and the step counter; one per thread.
// To branch an episode, save and restore qpos/qvel (set_state); never mj_copyData (it copies
// the whole ~10 MB stack).

#include "tasks/rng.hpp"

#include <mujoco/mujoco.h>

#include <cstdint>
#include <limits>
#include <memory>
#include <span>
#include <string>
#include <string_view>
#include <vector>

namespace hipode::tasks {

enum class TaskId { kHopper, kHalfCheetah, kWalker2d };

// An open interval (low, high); infinite bounds mean "no bound".
struct OpenRange {
  double low = -std::numeric_limits<double>::infinity();
  double high = std::numeric_limits<double>::infinity();
  bool contains(double x) const { return low < x && x < high; }
};

enum class NoiseKind { kUniform, kNormal };

// Everything Gym v4 says about a task besides the model file.
struct TaskFacts {
  TaskId id;
  std::string name;                  // "hopper", "halfcheetah", "walker2d"
  std::string model_file;            // embedded model, e.g. "hopper.xml"
  int observation_dim;               // nq - 1 + nv (rootx is excluded)
  int action_dim;                    // nu
  int frame_skip;                    // mj_step calls per env step
  int max_episode_steps;             // truncation limit (TimeLimit)
  double forward_reward_weight;      // x-velocity weight
  double ctrl_cost_weight;           // weight of sum(a^2)
  double healthy_reward;             // paid on every step, including the terminating one (v4)
  bool terminate_when_unhealthy;     // false: no termination at all
  OpenRange healthy_z;               // qpos[1]
  OpenRange healthy_angle;           // qpos[2]
  OpenRange healthy_state;           // every entry of (qpos[2:], qvel)
  double qpos_noise_scale;           // qpos = qpos0 + U(-s, s)
  double qvel_noise_scale;           // qvel = s * U(-1, 1) or s * N(0, 1)
  NoiseKind qvel_noise;
  double observation_velocity_clip;  // qvel clipped to [-c, c] in the observation; inf = none
};

const TaskFacts& task_facts(TaskId id);
// Accepts "hopper", "Hopper", "hopper-v4", "half_cheetah", "HalfCheetah-v4", "walker2d", ...
TaskId parse_task_id(std::string_view name);
std::vector<TaskId> all_task_ids();
// The model XML compiled into the library (the same text as common/tasks/models/<file>).
std::string_view embedded_model_xml(std::string_view model_file);

// D4RL's reference returns of a task (d4rl/infos.py REF_MIN_SCORE / REF_MAX_SCORE of the -v2
// datasets): a uniform random policy and the expert (SAC) policy. The one place they live.
struct ReferenceReturns {
  double random;  // REF_MIN_SCORE
  double expert;  // REF_MAX_SCORE
};
ReferenceReturns d4rl_reference_returns(TaskId id);
// D4RL's normalized score, 100 * (R - random) / (expert - random): 0 random, 100 expert.
double d4rl_normalized_score(TaskId id, double episode_return);

// ---------------------------------------------------------------------------------------------
// Pure functions of states: the same rules the episode applies, usable on recorded datasets.

struct RewardTerms {
  double forward_reward;  // forward_reward_weight * (x_after - x_before) / dt
  double healthy_reward;  // healthy_reward when healthy or terminate_when_unhealthy
  double ctrl_cost;       // ctrl_cost_weight * sum(a^2), on the action as given (unclipped)
  double total() const { return forward_reward + healthy_reward - ctrl_cost; }
};

// qpos (nq), qvel (nv)
bool is_healthy(const TaskFacts& facts, std::span<const double> qpos, std::span<const double> qvel);
// out (observation_dim) = qpos[1:], clip(qvel)
void compute_observation(const TaskFacts& facts, std::span<const double> qpos,
                         std::span<const double> qvel, std::span<double> out);
// Reward of the step from qpos_before (nq) to qpos_after (nq) under action (nu); dt = env step.
RewardTerms compute_reward(const TaskFacts& facts, double dt, std::span<const double> qpos_before,
                           std::span<const double> action, std::span<const double> qpos_after,
                           std::span<const double> qvel_after);
// The simulator state of an observation: qpos = [x = 0, obs[0 : nq-1]], qvel = obs[nq-1 :]
// (velocities as observed, clipped or not). These tasks' dynamics do not depend on x.
void state_from_observation(std::span<const float> obs, std::span<double> qpos, std::span<double> qvel);

// MuJoCo's checks of position, velocity and acceleration, summed: when one fires, mj_step has reset
// the state to the model's rest pose (and printed a warning) instead of integrating, so a count
// that grew across a step marks the step's state unstable.
int instability_warnings(const mjData& d);

// ---------------------------------------------------------------------------------------------

struct ModelDeleter {
  void operator()(mjModel* m) const { mj_deleteModel(m); }
};
struct DataDeleter {
  void operator()(mjData* d) const { mj_deleteData(d); }
};

class Task {
 public:
  // The built-in task with its embedded model.
  static std::shared_ptr<const Task> make(TaskId id);
  static std::shared_ptr<const Task> make(std::string_view name) { return make(parse_task_id(name)); }
  // A task from given facts and model text (tests, variants); checks the model fits the facts.
  static std::shared_ptr<const Task> from_xml(TaskFacts facts, std::string_view model_xml);

  const TaskFacts& facts() const { return facts_; }
  const mjModel* model() const { return model_.get(); }
  std::string_view model_xml() const { return model_xml_; }
  const std::string& name() const { return facts_.name; }

  int observation_dim() const { return facts_.observation_dim; }
  int action_dim() const { return model_->nu; }
  int nq() const { return model_->nq; }
  int nv() const { return model_->nv; }
  double dt() const { return model_->opt.timestep * facts_.frame_skip; }  // env step, seconds
  // Control range of actuator i: [ctrl_low(i), ctrl_high(i)].
  double ctrl_low(int i) const { return model_->actuator_ctrlrange[2 * i]; }
  double ctrl_high(int i) const { return model_->actuator_ctrlrange[2 * i + 1]; }

 private:
  Task(TaskFacts facts, std::string model_xml, std::unique_ptr<mjModel, ModelDeleter> model);

  TaskFacts facts_;
  std::string model_xml_;
  std::unique_ptr<mjModel, ModelDeleter> model_;
};

struct StepResult {
  double reward;
  bool terminated;  // the task's termination rule fired (unhealthy): do not bootstrap
  bool truncated;   // the step limit was reached: bootstrap through it (D4RL "timeouts")
  RewardTerms terms;
  bool done() const { return terminated || truncated; }
};

class Episode {
 public:
  explicit Episode(std::shared_ptr<const Task> task);

  // Gym's reset: mj_resetData, qpos0 + noise, qvel noise, mj_forward. Bit-identical per seed.
  void reset(std::uint64_t seed);
  // Apply action (nu) for frame_skip mj_steps. Throws std::logic_error if the episode is done
  // or was never reset.
  StepResult step(std::span<const double> action);
  StepResult step(std::span<const float> action);

  // Set the physics state (nq, nv) and recompute derived quantities (mj_forward); the step
  // counter is left alone. For branching from saved states.
  void set_state(std::span<const double> qpos, std::span<const double> qvel);

  const Task& task() const { return *task_; }
  const std::shared_ptr<const Task>& task_ptr() const { return task_; }
  std::span<const double> observation() const { return observation_; }  // (observation_dim)
  std::span<const double> qpos() const { return {data_->qpos, static_cast<std::size_t>(task_->nq())}; }  // (nq)
  std::span<const double> qvel() const { return {data_->qvel, static_cast<std::size_t>(task_->nv())}; }  // (nv)
  int steps() const { return steps_; }
  bool done() const { return done_; }
  const mjData* data() const { return data_.get(); }

 private:
  StepResult advance();  // data_->ctrl already set

  std::shared_ptr<const Task> task_;
  std::unique_ptr<mjData, DataDeleter> data_;
  Rng rng_;
  std::vector<double> observation_;  // (observation_dim)
  std::vector<double> qpos_before_;  // (nq) scratch for the reward
  std::vector<double> action_;       // (nu) the action as given, for the control cost
  int steps_ = 0;
  bool started_ = false;
  bool done_ = false;
};

// Uniform random action in each actuator's control range (Gym's action_space.sample()).
void sample_uniform_action(const Task& task, Rng& rng, std::span<double> action);

}  // namespace hipode::tasks
