#include "nn/learners/sac.hpp"

#include <algorithm>
#include <bit>
#include <cmath>
#include <stdexcept>

#include "nn/losses.hpp"
#include "nn/rng.hpp"
#include "nn/portable_math.hpp"

namespace hipode::nn {

namespace {

TanhGaussianSpec policy_spec(const SacConfig& c) { return {c.max_action, c.log_std_min, c.log_std_max, 0.0f}; }

// A float array of (rows x n) as one block with one view; empty arrays are not written (a
// view cannot be empty), the caller stores n.
void save_floats(CheckpointWriter& writer, const std::string& name, int rows, const std::vector<float>& values) {
  const std::size_t cols = values.size() / static_cast<std::size_t>(rows);
  if (cols == 0) return;
  ParamLayout layout;
  layout.add(name, rows, static_cast<int>(cols));
  Vector block = Vector::Zero(static_cast<Eigen::Index>(layout.size()));
  std::copy(values.begin(), values.end(), block.data());
  writer.add_block(name, layout, block);
}

void load_floats(const CheckpointReader& reader, const std::string& name, int rows, std::size_t cols,
                 std::vector<float>& values) {
  values.clear();
  if (cols == 0) return;
  ParamLayout layout;
  layout.add(name, rows, static_cast<int>(cols));
  Vector block;
  reader.read_block(name, layout, block);
  values.assign(block.data(), block.data() + static_cast<std::size_t>(rows) * cols);
}

// A stored setting must equal this run's: resuming with other settings would silently
// continue a different experiment.
void expect_setting(const CheckpointReader& reader, const std::string& name, std::int64_t expected) {
  const std::int64_t stored = reader.read_int(name);
  if (stored != expected)
    throw CheckpointError("checkpoint " + reader.path() + ": " + name + " is " + std::to_string(stored) +
                          ", this run has " + std::to_string(expected) + " (resume with the same settings)");
}

constexpr std::uint64_t kTrainerRngStream = 0x6A09E667F3BCC908ULL;
constexpr std::uint64_t kEpisodeSeedStream = 0xBB67AE8584CAA73BULL;

}  // namespace

// ---- Sac ----------------------------------------------------------------------------------

Sac::Sac(const SacConfig& config, int obs_dim, int act_dim)
    : config_(config),
      obs_dim_(obs_dim),
      act_dim_(act_dim),
      target_entropy_(config.target_entropy != 0.0f ? config.target_entropy : -static_cast<float>(act_dim)),
      normalizer_(StateNormalizer::identity(obs_dim)),
      rng_(config.seed),
      actor_(obs_dim, act_dim, config.actor_hidden, policy_spec(config), actor_layout_),
      critic_(obs_dim, act_dim, {0, config.critic_hidden, 0}, critic_layout_),
      actor_net_(actor_layout_, {config.actor_lr}),
      critic_net_(critic_layout_, {config.critic_lr}),
      critic_target_(critic_layout_, false) {
  alpha_layout_.add("log_alpha", 1, 1);
  alpha_net_ = TrainedNet(alpha_layout_, {config.alpha_lr});
  alpha_net_.params.values()(0) = config.initial_log_alpha;
  actor_.init(actor_net_.params, rng_);
  critic_.init(critic_net_.params, rng_);
  critic_target_.copy_values_from(critic_net_.params);
}

float Sac::alpha() const {
  return config_.automatic_entropy_tuning ? std::exp(alpha_net_.params.values()(0)) : config_.fixed_alpha;
}

Metrics Sac::train_step(const Batch& b) {
  ensure_shape(noise_.policy, act_dim_, b.size());
  ensure_shape(noise_.next_policy, act_dim_, b.size());
  rng_.fill_normal(noise_.policy);
  rng_.fill_normal(noise_.next_policy);
  return train_step(b, noise_);
}

Metrics Sac::train_step(const Batch& b, const SacNoise& noise) {
  ++total_it_;
  const Eigen::Index n = b.size();
  const float inv_n = 1.0f / static_cast<float>(n);
  // The temperature of this step is the one before its own update (rlkit).
  const float alpha = this->alpha();

  // ---- Policy loss mean(alpha log pi(a|s) - min Q(s, a)), a ~ pi(s) reparameterised ----
  actor_.sample(actor_net_.params, ws_pi_, b.obs, noise.policy);
  critic_.forward(critic_net_.params, ws_critic_pi_, b.obs, ws_pi_.action);
  const Matrix& qp1 = critic_.q_value(ws_critic_pi_, 0);
  const Matrix& qp2 = critic_.q_value(ws_critic_pi_, 1);
  const Eigen::ArrayXXd policy_terms =
      alpha * ws_pi_.log_prob.array().cast<double>() - qp1.cwiseMin(qp2).array().cast<double>();
  const double policy_loss = sum(policy_terms.data(), static_cast<long>(policy_terms.size())) / static_cast<double>(n);
  // d/dQ of -min(Q1, Q2): -1/B to the smaller critic only (torch.min's gradient routing).
  dq_pi1_ = (qp1.array() <= qp2.array()).select(-inv_n, Eigen::ArrayXXf::Zero(1, n)).matrix();
  dq_pi2_ = (qp1.array() <= qp2.array()).select(0.0f, Eigen::ArrayXXf::Constant(1, n, -inv_n)).matrix();
  critic_.backward(critic_net_.params, ws_critic_pi_, dq_pi1_, dq_pi2_, &dpi_action_, Mlp::Grads::kInputOnly);
  dlogp_pi_ = RowVector::Constant(n, alpha * inv_n);
  actor_net_.params.zero_grad();
  actor_.backward(actor_net_.params, ws_pi_, dpi_action_, dlogp_pi_);

  // ---- Temperature loss -log_alpha mean(log pi + target_entropy), log pi detached ----
  const double entropy_gap = mean_in_double(ws_pi_.log_prob.array() + target_entropy_);
  const double alpha_loss = -static_cast<double>(alpha_net_.params.values()(0)) * entropy_gap;

  // ---- Soft TD target r + gamma (1 - d) (min Q'(s', a') - alpha log pi(a'|s')), a' ~ pi(s') ----
  actor_.sample(actor_net_.params, ws_next_, b.next_obs, noise.next_policy);
  critic_.forward(critic_target_, ws_critic_target_, b.next_obs, ws_next_.action);
  twin_min(target_q_, critic_.q_value(ws_critic_target_, 0), critic_.q_value(ws_critic_target_, 1));
  target_q_ = b.rewards + (config_.discount * (1.0f - b.terminals.array()) *
                           (target_q_.array() - alpha * ws_next_.log_prob.array()))
                              .matrix();

  // ---- Critic loss mse(Q1(s, a), y) + mse(Q2(s, a), y) ----
  critic_.forward(critic_net_.params, ws_critic_, b.obs, b.actions);
  const Matrix& q1 = critic_.q_value(ws_critic_, 0);
  const Matrix& q2 = critic_.q_value(ws_critic_, 1);
  const double q1_loss = mse_loss(q1, target_q_), q2_loss = mse_loss(q2, target_q_);
  mse_loss_backward(dq1_, q1, target_q_);
  mse_loss_backward(dq2_, q2, target_q_);
  critic_net_.params.zero_grad();
  critic_.backward(critic_net_.params, ws_critic_, dq1_, dq2_, nullptr);

  // ---- Steps in rlkit's order: temperature, policy, critics; then the target critics ----
  if (config_.automatic_entropy_tuning) {
    alpha_net_.params.grads()(0) = static_cast<float>(-entropy_gap);
    alpha_net_.adam.step(alpha_net_.params);
  }
  actor_net_.adam.step(actor_net_.params);
  critic_net_.adam.step(critic_net_.params);
  soft_update(critic_target_, critic_net_.params, config_.tau);

  Metrics metrics;
  metrics["policy_loss"] = policy_loss;
  metrics["alpha_loss"] = alpha_loss;
  metrics["alpha"] = alpha;
  metrics["log_pi"] = mean(ws_pi_.log_prob);
  metrics["q1_loss"] = q1_loss;
  metrics["q2_loss"] = q2_loss;
  metrics["q1_mean"] = mean(q1);
  return metrics;
}

void Sac::act(ConstMatrixRef raw_obs, Matrix& actions) {
  actor_.deterministic_action(actor_net_.params, ws_act_, raw_obs, actions);
}

void Sac::sample_action(ConstMatrixRef raw_obs, ConstMatrixRef noise, Matrix& actions) {
  actor_.sample(actor_net_.params, ws_act_, raw_obs, noise);
  actions = ws_act_.action;
}

double Sac::flops_per_step(int batch_size) const {
  // FLOPs = 2 x multiply-adds; a backward pass costs two forwards (dW and dX products).
  const double b = batch_size;
  const double q = 2.0 * critic_.forward_macs_per_sample();  // both critics
  const double pi = 2.0 * actor_.mlp().forward_macs_per_sample();
  // Policy: sample at s (forward + backward), at s' (forward). Critics: at pi(s) forward and
  // dX only, targets at s' forward, at data actions forward + backward.
  return b * (3 * pi + pi) + b * (2 * q + q + 3 * q);
}

std::vector<StateRecord> Sac::training_state() {
  return {{"total_steps", &total_it_},
          {"rng", &rng_},
          {"normalizer", &normalizer_},
          {"actor", &actor_net_},
          {"critic", &critic_net_},
          {"log_alpha", &alpha_net_},
          {"critic_target", &critic_target_}};
}

// ---- Policy files ---------------------------------------------------------------------------

namespace {

// Views of the policy file's side blocks.
ParamLayout log_std_head_layout(int act_dim, int last_hidden) {
  ParamLayout layout;
  layout.add("actor_log_std.weight", act_dim, last_hidden);
  layout.add("actor_log_std.bias", act_dim, 1);
  return layout;
}
ParamLayout eval_layout() {
  ParamLayout layout;
  layout.add("return_mean", 1, 1);
  layout.add("return_std", 1, 1);
  return layout;
}
ParamLayout spec_layout() {
  ParamLayout layout;
  layout.add("max_action", 1, 1);
  layout.add("log_std_min", 1, 1);
  layout.add("log_std_max", 1, 1);
  return layout;
}

// "actor.l1.weight" <-> "policy.l1.weight": the mlp views of the two layouts.
std::string policy_view_name(const std::string& actor_view) { return "policy." + actor_view.substr(6); }

}  // namespace

void save_policy_file(const std::string& path, const Sac& sac, const PolicyFileInfo& info) {
  const SacConfig& c = sac.config();
  const Parameters& policy = sac.policy_params();
  const ParamLayout& policy_layout = policy.layout();
  const int obs_dim = sac.policy().mlp().input_dim();
  const int act_dim = sac.policy().act_dim();

  // Deterministic actor: the policy's layers with the mean rows of the output layer, so
  // max_action tanh(actor(s)) is the policy's deterministic action.
  ParamLayout actor_layout;
  const DeterministicActor actor(obs_dim, act_dim, c.actor_hidden, c.max_action, actor_layout);
  Parameters actor_params(actor_layout, false);
  for (std::size_t v = 0; v < actor_layout.views().size(); ++v) {
    const TensorView& view = actor_layout.view(static_cast<int>(v));
    const int source = policy_layout.find(policy_view_name(view.name));
    if (source < 0) throw std::logic_error("save_policy_file: policy has no view for " + view.name);
    actor_params.value(static_cast<int>(v)) = policy.value(source).topRows(view.rows);
  }
  const std::string last = "policy.l" + std::to_string(c.actor_hidden.size());
  const ParamLayout head_layout = log_std_head_layout(act_dim, c.actor_hidden.back());
  Parameters head(head_layout, false);
  head.value(0) = policy.value(policy_layout.find(last + ".weight")).bottomRows(act_dim);
  head.value(1) = policy.value(policy_layout.find(last + ".bias")).bottomRows(act_dim);

  CheckpointWriter writer;
  writer.add_parameters("actor", actor_params);
  writer.add_parameters("actor_log_std", head);
  sac.normalizer().save(writer, "normalizer");
  Parameters spec(spec_layout(), false);
  spec.value(0)(0, 0) = c.max_action;
  spec.value(1)(0, 0) = c.log_std_min;
  spec.value(2)(0, 0) = c.log_std_max;
  writer.add_parameters("policy_spec", spec);
  Parameters eval(eval_layout(), false);
  eval.value(0)(0, 0) = static_cast<float>(info.eval_return_mean);
  eval.value(1)(0, 0) = static_cast<float>(info.eval_return_std);
  writer.add_parameters("eval", eval);
  writer.add_int("env_steps", info.env_steps);
  writer.add_int("eval_episodes", info.eval_episodes);
  for (std::size_t i = 0; i < c.actor_hidden.size(); ++i) writer.add_int("hidden." + std::to_string(i), c.actor_hidden[i]);
  writer.write(path);
}

LoadedPolicy load_policy_file(const std::string& path, int obs_dim, int act_dim, const std::vector<int>& hidden,
                              float max_action) {
  const CheckpointReader reader(path);
  Parameters spec(spec_layout(), false);
  reader.read_parameters("policy_spec", spec);
  if (spec.value(0)(0, 0) != max_action)
    throw CheckpointError("checkpoint " + path + ": policy max_action is " + std::to_string(spec.value(0)(0, 0)) +
                          ", expected " + std::to_string(max_action));
  LoadedPolicy out;
  out.actor = DeterministicActor(obs_dim, act_dim, hidden, max_action, out.actor_layout);
  out.actor_params = Parameters(out.actor_layout, false);
  reader.read_parameters("actor", out.actor_params);
  Parameters head(log_std_head_layout(act_dim, hidden.back()), false);
  reader.read_parameters("actor_log_std", head);

  out.policy = TanhGaussianPolicy(obs_dim, act_dim, hidden, {max_action, spec.value(1)(0, 0), spec.value(2)(0, 0), 0.0f},
                                  out.policy_layout);
  out.policy_params = Parameters(out.policy_layout, false);
  for (std::size_t v = 0; v < out.actor_layout.views().size(); ++v) {
    const TensorView& view = out.actor_layout.view(static_cast<int>(v));
    out.policy_params.value(out.policy_layout.find(policy_view_name(view.name))).topRows(view.rows) =
        out.actor_params.value(static_cast<int>(v));
  }
  const std::string last = "policy.l" + std::to_string(hidden.size());
  out.policy_params.value(out.policy_layout.find(last + ".weight")).bottomRows(act_dim) = head.value(0);
  out.policy_params.value(out.policy_layout.find(last + ".bias")).bottomRows(act_dim) = head.value(1);

  Parameters eval(eval_layout(), false);
  reader.read_parameters("eval", eval);
  out.info.env_steps = reader.read_int("env_steps");
  out.info.eval_episodes = static_cast<int>(reader.read_int("eval_episodes"));
  out.info.eval_return_mean = eval.value(0)(0, 0);
  out.info.eval_return_std = eval.value(1)(0, 0);
  return out;
}

// ---- SacOnlineTrainer ----------------------------------------------------------------------------

SacOnlineTrainer::SacOnlineTrainer(const SacOnlineConfig& config, OnlineEnv& env)
    : config_(config),
      env_(env),
      sac_(config.sac, env.obs_dim(), env.act_dim()),
      rng_(config.sac.seed ^ kTrainerRngStream),
      identity_(StateNormalizer::identity(env.obs_dim())),
      obs_(env.obs_dim()),
      next_obs_(env.obs_dim()),
      obs_col_(env.obs_dim(), 1),
      noise_col_(env.act_dim(), 1),
      action_col_(env.act_dim(), 1) {
  if (config.replay_capacity == 0 || config.batch_size <= 0)
    throw std::invalid_argument("SacOnlineTrainer: replay capacity and batch size must be positive");
  if (config.update_after < 1)
    throw std::invalid_argument("SacOnlineTrainer: update_after must be >= 1 (batches need transitions)");
  replay_.obs_dim = env.obs_dim();
  replay_.act_dim = env.act_dim();
  replay_.reserve(config.replay_capacity);
}

std::uint64_t SacOnlineTrainer::episode_seed(std::int64_t episode) const {
  return mix_seed(config_.sac.seed, kEpisodeSeedStream, episode);
}

std::size_t SacOnlineTrainer::replay_index(std::int64_t back) const {
  const std::size_t cap = config_.replay_capacity;
  return (replay_next_ + cap - static_cast<std::size_t>(back) % cap) % cap;
}

void SacOnlineTrainer::store_transition(const float* obs, const float* action, float reward, const float* next_obs,
                                        bool terminal) {
  const int od = replay_.obs_dim, ad = replay_.act_dim;
  if (replay_.size() < config_.replay_capacity) {
    replay_.add(obs, action, reward, next_obs, terminal);
  } else {  // full: overwrite the oldest
    const std::size_t i = replay_next_;
    std::copy(obs, obs + od, replay_.obs.begin() + static_cast<std::ptrdiff_t>(i * od));
    std::copy(action, action + ad, replay_.actions.begin() + static_cast<std::ptrdiff_t>(i * ad));
    replay_.rewards[i] = reward;
    std::copy(next_obs, next_obs + od, replay_.next_obs.begin() + static_cast<std::ptrdiff_t>(i * od));
    replay_.terminals[i] = terminal ? 1.0f : 0.0f;
  }
  replay_next_ = (replay_next_ + 1) % config_.replay_capacity;
}

void SacOnlineTrainer::step() {
  const int ad = replay_.act_dim;
  if (!in_episode_) {
    env_.reset(episode_seed(episodes_), obs_);
    ++episodes_;
    episode_steps_ = 0;
    episode_return_ = 0;
    in_episode_ = true;
  }
  if (env_steps_ < config_.start_steps) {
    const float m = config_.sac.max_action;
    for (int j = 0; j < ad; ++j) action_col_(j, 0) = rng_.uniform(-m, m);
  } else {
    std::copy(obs_.begin(), obs_.end(), obs_col_.data());
    rng_.fill_normal(noise_col_);
    sac_.sample_action(obs_col_, noise_col_, action_col_);
  }
  const EnvStep r = env_.step({action_col_.data(), static_cast<std::size_t>(ad)}, next_obs_);
  store_transition(obs_.data(), action_col_.data(), r.reward, next_obs_.data(), r.terminated);
  ++env_steps_;
  ++episode_steps_;
  episode_return_ += r.reward;
  std::swap(obs_, next_obs_);
  if (r.terminated || r.truncated) {
    episode_returns_.push_back(static_cast<float>(episode_return_));
    episode_lengths_.push_back(static_cast<float>(episode_steps_));
    in_episode_ = false;
  }
  if (env_steps_ >= config_.update_after) {
    for (int k = 0; k < config_.updates_per_step; ++k) {
      sample_batch(replay_, identity_, config_.batch_size, rng_, batch_);
      last_update_ = sac_.train_step(batch_);
    }
  }
}

void SacOnlineTrainer::save(const std::string& path) const {
  CheckpointWriter writer;
  // Settings, checked on load.
  writer.add_int("trainer.seed", static_cast<std::int64_t>(config_.sac.seed));
  writer.add_int("trainer.batch_size", config_.batch_size);
  writer.add_int("trainer.replay_capacity", static_cast<std::int64_t>(config_.replay_capacity));
  writer.add_int("trainer.start_steps", config_.start_steps);
  writer.add_int("trainer.update_after", config_.update_after);
  writer.add_int("trainer.updates_per_step", config_.updates_per_step);
  // Progress.
  writer.add_int("trainer.env_steps", env_steps_);
  writer.add_int("trainer.episodes", episodes_);
  writer.add_int("trainer.episode_steps", episode_steps_);
  writer.add_int("trainer.in_episode", in_episode_ ? 1 : 0);
  writer.add_int("trainer.episode_return_bits", std::bit_cast<std::int64_t>(episode_return_));
  writer.add_int("trainer.finished_episodes", static_cast<std::int64_t>(episode_returns_.size()));
  save_floats(writer, "trainer.episode_returns", 1, episode_returns_);
  save_floats(writer, "trainer.episode_lengths", 1, episode_lengths_);
  save_rng(writer, "trainer.rng", rng_);
  // Replay ring, as stored (not unrolled), with its write position.
  writer.add_int("replay.size", static_cast<std::int64_t>(replay_.size()));
  writer.add_int("replay.next", static_cast<std::int64_t>(replay_next_));
  save_floats(writer, "replay.obs", replay_.obs_dim, replay_.obs);
  save_floats(writer, "replay.actions", replay_.act_dim, replay_.actions);
  save_floats(writer, "replay.rewards", 1, replay_.rewards);
  save_floats(writer, "replay.next_obs", replay_.obs_dim, replay_.next_obs);
  save_floats(writer, "replay.terminals", 1, replay_.terminals);
  sac_.save_to(writer, "sac.");
  writer.write(path);
}

void SacOnlineTrainer::load(const std::string& path) {
  const CheckpointReader reader(path);
  expect_setting(reader, "trainer.seed", static_cast<std::int64_t>(config_.sac.seed));
  expect_setting(reader, "trainer.batch_size", config_.batch_size);
  expect_setting(reader, "trainer.replay_capacity", static_cast<std::int64_t>(config_.replay_capacity));
  expect_setting(reader, "trainer.start_steps", config_.start_steps);
  expect_setting(reader, "trainer.update_after", config_.update_after);
  expect_setting(reader, "trainer.updates_per_step", config_.updates_per_step);

  env_steps_ = reader.read_int("trainer.env_steps");
  episodes_ = reader.read_int("trainer.episodes");
  episode_steps_ = reader.read_int("trainer.episode_steps");
  in_episode_ = reader.read_int("trainer.in_episode") != 0;
  episode_return_ = std::bit_cast<double>(reader.read_int("trainer.episode_return_bits"));
  const auto finished = static_cast<std::size_t>(reader.read_int("trainer.finished_episodes"));
  load_floats(reader, "trainer.episode_returns", 1, finished, episode_returns_);
  load_floats(reader, "trainer.episode_lengths", 1, finished, episode_lengths_);
  load_rng(reader, "trainer.rng", rng_);

  const auto size = static_cast<std::size_t>(reader.read_int("replay.size"));
  replay_next_ = static_cast<std::size_t>(reader.read_int("replay.next"));
  if (size > config_.replay_capacity || replay_next_ >= config_.replay_capacity)
    throw CheckpointError("checkpoint " + path + ": replay size/position exceed the capacity");
  load_floats(reader, "replay.obs", replay_.obs_dim, size, replay_.obs);
  load_floats(reader, "replay.actions", replay_.act_dim, size, replay_.actions);
  load_floats(reader, "replay.rewards", 1, size, replay_.rewards);
  load_floats(reader, "replay.next_obs", replay_.obs_dim, size, replay_.next_obs);
  load_floats(reader, "replay.terminals", 1, size, replay_.terminals);
  replay_.obs.reserve(config_.replay_capacity * replay_.obs_dim);
  replay_.actions.reserve(config_.replay_capacity * replay_.act_dim);
  replay_.rewards.reserve(config_.replay_capacity);
  replay_.next_obs.reserve(config_.replay_capacity * replay_.obs_dim);
  replay_.terminals.reserve(config_.replay_capacity);
  sac_.load_from(reader, "sac.");

  if (!in_episode_) return;
  // Bring the environment to where the run stopped: reset the episode in progress and replay
  // its stored actions. Every observation must match the replay bit for bit, else the
  // environment is not the one the run was made with.
  if (episode_steps_ < 1 || static_cast<std::size_t>(episode_steps_) > size)
    throw CheckpointError("checkpoint " + path + ": the episode in progress is not in the replay");
  const int od = replay_.obs_dim, ad = replay_.act_dim;
  env_.reset(episode_seed(episodes_ - 1), obs_);
  for (std::int64_t back = episode_steps_; back >= 1; --back) {
    const std::size_t i = replay_index(back);
    if (!std::equal(obs_.begin(), obs_.end(), replay_.obs.begin() + static_cast<std::ptrdiff_t>(i * od)))
      throw CheckpointError("checkpoint " + path + ": the environment does not reproduce the stored episode " +
                            "(observation " + std::to_string(episode_steps_ - back) +
                            " differs): a different task or model?");
    const EnvStep r = env_.step({replay_.actions.data() + i * ad, static_cast<std::size_t>(ad)}, next_obs_);
    if (r.terminated || r.truncated)
      throw CheckpointError("checkpoint " + path + ": the replayed episode ended early (a different task?)");
    std::swap(obs_, next_obs_);
  }
  const std::size_t last = replay_index(1);
  if (!std::equal(obs_.begin(), obs_.end(), replay_.next_obs.begin() + static_cast<std::ptrdiff_t>(last * od)))
    throw CheckpointError("checkpoint " + path + ": the environment does not reproduce the stored episode");
}

}  // namespace hipode::nn
