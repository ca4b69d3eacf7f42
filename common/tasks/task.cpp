#include "tasks/task.hpp"

#include <algorithm>
#include <cmath>
#include <cstring>
#include <mutex>
#include <stdexcept>

namespace hipode::tasks {

// ---------------------------------------------------------------------------------------------
// Rules as pure functions

bool is_healthy(const TaskFacts& facts, std::span<const double> qpos, std::span<const double> qvel) {
  if (!facts.terminate_when_unhealthy) return true;
  if (!facts.healthy_z.contains(qpos[1])) return false;
  if (!facts.healthy_angle.contains(qpos[2])) return false;
  // Gym's state_vector()[2:]: qpos without rootx and rootz, then qvel.
  for (std::size_t i = 2; i < qpos.size(); ++i)
    if (!facts.healthy_state.contains(qpos[i])) return false;
  for (double v : qvel)
    if (!facts.healthy_state.contains(v)) return false;
  return true;
}

void compute_observation(const TaskFacts& facts, std::span<const double> qpos,
                         std::span<const double> qvel, std::span<double> out) {
  const double clip = facts.observation_velocity_clip;
  std::size_t k = 0;
  for (std::size_t i = 1; i < qpos.size(); ++i) out[k++] = qpos[i];
  for (double v : qvel) out[k++] = std::clamp(v, -clip, clip);
}

RewardTerms compute_reward(const TaskFacts& facts, double dt, std::span<const double> qpos_before,
                           std::span<const double> action, std::span<const double> qpos_after,
                           std::span<const double> qvel_after) {
  RewardTerms terms{};
  const double x_velocity = (qpos_after[0] - qpos_before[0]) / dt;
  terms.forward_reward = facts.forward_reward_weight * x_velocity;
  // v4: float(is_healthy or terminate_when_unhealthy) * healthy_reward.
  const bool paid = facts.terminate_when_unhealthy || is_healthy(facts, qpos_after, qvel_after);
  terms.healthy_reward = paid ? facts.healthy_reward : 0.0;
  double sum_sq = 0.0;
  for (double a : action) sum_sq += a * a;
  terms.ctrl_cost = facts.ctrl_cost_weight * sum_sq;
  return terms;
}

// ---------------------------------------------------------------------------------------------
// Task

namespace {

std::unique_ptr<mjModel, ModelDeleter> compile_model(const std::string& name, std::string_view xml) {
  // MuJoCo 2.2 does not promise that the XML compiler is reentrant; tasks are made rarely.
  static std::mutex compiler_mutex;
  const std::lock_guard<std::mutex> lock(compiler_mutex);
  // mjVFS holds 2000 file names of 1000 bytes: keep it off the stack.
  auto vfs = std::make_unique<mjVFS>();
  mj_defaultVFS(vfs.get());
  const std::string file = name + ".xml";
  if (mj_makeEmptyFileVFS(vfs.get(), file.c_str(), static_cast<int>(xml.size())) != 0)
    throw std::runtime_error("task '" + name + "': cannot create the model file in MuJoCo's VFS");
  const int index = mj_findFileVFS(vfs.get(), file.c_str());
  std::memcpy(vfs->filedata[index], xml.data(), xml.size());
  char error[1000] = "";
  mjModel* model = mj_loadXML(file.c_str(), vfs.get(), error, sizeof error);
  mj_deleteVFS(vfs.get());
  if (!model) throw std::runtime_error("task '" + name + "': MuJoCo rejected the model: " + error);
  return std::unique_ptr<mjModel, ModelDeleter>(model);
}

}  // namespace

Task::Task(TaskFacts facts, std::string model_xml, std::unique_ptr<mjModel, ModelDeleter> model)
    : facts_(std::move(facts)), model_xml_(std::move(model_xml)), model_(std::move(model)) {}

std::shared_ptr<const Task> Task::make(TaskId id) {
  const TaskFacts& facts = task_facts(id);
  return from_xml(facts, embedded_model_xml(facts.model_file));
}

std::shared_ptr<const Task> Task::from_xml(TaskFacts facts, std::string_view model_xml) {
  auto model = compile_model(facts.name, model_xml);
  const int expected_obs = model->nq - 1 + model->nv;
  if (facts.observation_dim != expected_obs || facts.action_dim != model->nu)
    throw std::runtime_error("task '" + facts.name + "': model has obs " + std::to_string(expected_obs) +
                             " and act " + std::to_string(model->nu) + ", the facts say " +
                             std::to_string(facts.observation_dim) + " and " +
                             std::to_string(facts.action_dim));
  return std::shared_ptr<const Task>(new Task(std::move(facts), std::string(model_xml), std::move(model)));
}

// ---------------------------------------------------------------------------------------------
// Episode

Episode::Episode(std::shared_ptr<const Task> task)
    : task_(std::move(task)),
      data_(mj_makeData(task_->model())),
      observation_(static_cast<std::size_t>(task_->observation_dim())),
      qpos_before_(static_cast<std::size_t>(task_->nq())),
      action_(static_cast<std::size_t>(task_->action_dim())) {
  if (!data_) throw std::runtime_error("task '" + task_->name() + "': mj_makeData failed");
}

void Episode::reset(std::uint64_t seed) {
  const mjModel* m = task_->model();
  mjData* d = data_.get();
  const TaskFacts& facts = task_->facts();
  rng_.reseed(seed);
  mj_resetData(m, d);
  // Gym draws qpos noise first, then qvel noise.
  const double qs = facts.qpos_noise_scale;
  for (int i = 0; i < m->nq; ++i) d->qpos[i] = m->qpos0[i] + rng_.uniform(-qs, qs);
  const double vs = facts.qvel_noise_scale;
  for (int i = 0; i < m->nv; ++i)
    d->qvel[i] = facts.qvel_noise == NoiseKind::kUniform ? rng_.uniform(-vs, vs) : vs * rng_.normal();
  mj_forward(m, d);
  compute_observation(facts, qpos(), qvel(), observation_);
  steps_ = 0;
  started_ = true;
  done_ = false;
}

StepResult Episode::step(std::span<const double> action) {
  if (action.size() != action_.size())
    throw std::invalid_argument("task '" + task_->name() + "': action has " + std::to_string(action.size()) +
                                " entries, expected " + std::to_string(action_.size()));
  std::copy(action.begin(), action.end(), action_.begin());
  return advance();
}

StepResult Episode::step(std::span<const float> action) {
  if (action.size() != action_.size())
    throw std::invalid_argument("task '" + task_->name() + "': action has " + std::to_string(action.size()) +
                                " entries, expected " + std::to_string(action_.size()));
  std::copy(action.begin(), action.end(), action_.begin());
  return advance();
}

StepResult Episode::advance() {
  if (!started_) throw std::logic_error("task '" + task_->name() + "': step() before reset()");
  if (done_) throw std::logic_error("task '" + task_->name() + "': step() on a finished episode; reset() first");
  const mjModel* m = task_->model();
  mjData* d = data_.get();
  const TaskFacts& facts = task_->facts();

  std::copy(d->qpos, d->qpos + m->nq, qpos_before_.begin());
  // MuJoCo clamps ctrl to ctrlrange itself (ctrllimited); the cost uses the action as given.
  std::copy(action_.begin(), action_.end(), d->ctrl);
  for (int i = 0; i < facts.frame_skip; ++i) mj_step(m, d);
  ++steps_;

  StepResult result{};
  result.terms = compute_reward(facts, task_->dt(), qpos_before_, action_, qpos(), qvel());
  result.reward = result.terms.total();
  result.terminated = facts.terminate_when_unhealthy && !is_healthy(facts, qpos(), qvel());
  result.truncated = steps_ >= facts.max_episode_steps;
  done_ = result.done();
  compute_observation(facts, qpos(), qvel(), observation_);
  return result;
}

void Episode::set_state(std::span<const double> qpos_in, std::span<const double> qvel_in) {
  const mjModel* m = task_->model();
  if (qpos_in.size() != static_cast<std::size_t>(m->nq) || qvel_in.size() != static_cast<std::size_t>(m->nv))
    throw std::invalid_argument("task '" + task_->name() + "': set_state wants qpos (" + std::to_string(m->nq) +
                                ") and qvel (" + std::to_string(m->nv) + ")");
  mjData* d = data_.get();
  std::copy(qpos_in.begin(), qpos_in.end(), d->qpos);
  std::copy(qvel_in.begin(), qvel_in.end(), d->qvel);
  mj_forward(m, d);
  compute_observation(task_->facts(), qpos(), qvel(), observation_);
  started_ = true;
  done_ = false;
}

void state_from_observation(std::span<const float> obs, std::span<double> qpos, std::span<double> qvel) {
  qpos[0] = 0;
  for (std::size_t i = 1; i < qpos.size(); ++i) qpos[i] = obs[i - 1];
  for (std::size_t i = 0; i < qvel.size(); ++i) qvel[i] = obs[qpos.size() - 1 + i];
}

int instability_warnings(const mjData& d) {
  return d.warning[mjWARN_BADQPOS].number + d.warning[mjWARN_BADQVEL].number + d.warning[mjWARN_BADQACC].number;
}

void sample_uniform_action(const Task& task, Rng& rng, std::span<double> action) {
  for (int i = 0; i < task.action_dim(); ++i) action[i] = rng.uniform(task.ctrl_low(i), task.ctrl_high(i));
}

}  // namespace hipode::tasks
