#include "hipode/hipode_augmenter.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstring>
#include <numeric>
#include <stdexcept>
#include <type_traits>

#include <fmt/format.h>

#include "nn/checkpoint.hpp"
#include "nn/losses.hpp"
#include "method_support.hpp"
#include "nn/portable_math.hpp"

namespace hipode::augment {

using nn::ConstMatrixRef;
using nn::Matrix;
using nn::RowVector;
using nn::Vector;

// ---- names -------------------------------------------------------------------------------

const char* to_string(Method m) {
  switch (m) {
    case Method::kHipode: return "hipode";
    case Method::kRepeat: return "repeat";
    case Method::kStateNoise: return "state-noise";
  }
  return "?";
}
Method parse_method(const std::string& s) {
  if (s == "hipode") return Method::kHipode;
  if (s == "repeat") return Method::kRepeat;
  if (s == "state-noise") return Method::kStateNoise;
  throw std::invalid_argument("unknown HIPODE-family method '" + s + "' (hipode, repeat, state-noise)");
}
const char* to_string(Selection s) { return s == Selection::kArgmaxValue ? "argmax-value" : "random"; }
const char* to_string(NegativeSampling n) {
  switch (n) {
    case NegativeSampling::kGaussian: return "gaussian";
    case NegativeSampling::kUniform: return "uniform";
    case NegativeSampling::kNone: return "none";
  }
  return "?";
}
const char* to_string(ValueTarget t) { return t == ValueTarget::kTd ? "td" : "return"; }
ValueTarget parse_value_target(const std::string& s) {
  if (s == "td") return ValueTarget::kTd;
  if (s == "return") return ValueTarget::kReturn;
  throw std::invalid_argument("unknown value target '" + s + "' (td, return)");
}

Selection parse_selection(const std::string& s) {
  if (s == "argmax-value" || s == "value") return Selection::kArgmaxValue;
  if (s == "random" || s == "nov") return Selection::kRandom;
  throw std::invalid_argument("unknown selection '" + s + "' (argmax-value, random)");
}
NegativeSampling parse_negative_sampling(const std::string& s) {
  if (s == "gaussian") return NegativeSampling::kGaussian;
  if (s == "uniform") return NegativeSampling::kUniform;
  if (s == "none") return NegativeSampling::kNone;
  throw std::invalid_argument("unknown negative sampling '" + s + "' (gaussian, uniform, none)");
}

namespace {

// Every field of HipodeConfig by its config.json name, once, for config_json and config_from_json.
template <class Config, class Visit> void visit_fields(Config& c, Visit&& v) {
  v("method", c.method);
  v("cvae_hidden", c.cvae_hidden);
  v("latent_dim", c.latent_dim);
  v("cvae_kl_weight", c.cvae_kl_weight);
  v("cvae_lr", c.cvae_lr);
  v("prior_clip", c.prior_clip);
  v("candidates", c.candidates);
  v("value_hidden", c.value_hidden);
  v("value_lr", c.value_lr);
  v("discount", c.discount);
  v("expectile", c.expectile);
  v("value_target_tau", c.value_target_tau);
  v("value_target", c.value_target);
  v("negatives", c.negatives);
  v("negative_scale", c.negative_scale);
  v("negative_weight", c.negative_weight);
  v("inverse_hidden", c.inverse_hidden);
  v("inverse_lr", c.inverse_lr);
  v("forward_members", c.forward_members);
  v("forward_hidden", c.forward_hidden);
  v("forward_lr", c.forward_lr);
  v("forward_quantile", c.forward_quantile);
  v("holdout_fraction", c.holdout_fraction);
  v("forward_check", c.forward_check);
  v("reward_hidden", c.reward_hidden);
  v("reward_lr", c.reward_lr);
  v("reward", c.reward);
  v("termination", c.termination);
  v("batch_size", c.batch_size);
  v("train_steps", c.train_steps);
  v("seed", c.seed);
  v("selection", c.selection);
  v("per_state", c.per_state);
  v("horizon", c.horizon);
  v("state_noise_scale", c.state_noise_scale);
  v("max_action", c.max_action);
}

// The enums are words in config.json; everything else is itself.
template <class T> nlohmann::json field_json(const T& x) {
  if constexpr (std::is_enum_v<T>) return to_string(x);
  else return x;
}
void parse_word(const std::string& s, Method& x) { x = parse_method(s); }
void parse_word(const std::string& s, Selection& x) { x = parse_selection(s); }
void parse_word(const std::string& s, NegativeSampling& x) { x = parse_negative_sampling(s); }
void parse_word(const std::string& s, ValueTarget& x) { x = parse_value_target(s); }
void parse_word(const std::string& s, Source& x) { x = parse_source(s); }

}  // namespace

nlohmann::json config_json(const HipodeConfig& c) {
  nlohmann::json j = nlohmann::json::object();
  visit_fields(c, [&](const char* key, const auto& field) { j[key] = field_json(field); });
  return j;
}

HipodeConfig config_from_json(const nlohmann::json& j) {
  if (!j.is_object()) throw std::invalid_argument("HIPODE config: not a JSON object");
  HipodeConfig c;
  visit_fields(c, [&](const char* key, auto& field) {
    const auto it = j.find(key);
    if (it == j.end()) throw std::invalid_argument(std::string("HIPODE config: no key '") + key + "'");
    using T = std::decay_t<decltype(field)>;
    try {
      if constexpr (std::is_enum_v<T>) parse_word(it->template get<std::string>(), field);
      else field = it->template get<T>();
    } catch (const nlohmann::json::exception&) {
      throw std::invalid_argument(std::string("HIPODE config: '") + key + "' is " + it->dump() + ", of the wrong type");
    }
  });
  const nlohmann::json known = config_json(c);
  for (auto it = j.begin(); it != j.end(); ++it)
    if (!known.contains(it.key())) throw std::invalid_argument("HIPODE config: unknown key '" + it.key() + "'");
  return c;
}

double Diagnostics::value_lift() const {
  auto mean = [](const std::vector<float>& v) {
    return v.empty() ? 0.0 : std::accumulate(v.begin(), v.end(), 0.0) / static_cast<double>(v.size());
  };
  return mean(value_accepted) - mean(value_real_next);
}

// Adds the seconds since the last lap to `into`.
class Lap {
 public:
  void operator()(double& into) {
    const auto now = std::chrono::steady_clock::now();
    into += std::chrono::duration<double>(now - last_).count();
    last_ = now;
  }
 private:
  std::chrono::steady_clock::time_point last_ = std::chrono::steady_clock::now();
};

std::uint64_t config_hash(const HipodeConfig& c, int obs_dim, int act_dim) {
  Fnv f;
  f.value(int(c.method));
  f.ints(c.cvae_hidden);
  f.value(c.latent_dim);
  f.value(c.cvae_kl_weight);
  f.value(c.cvae_lr);
  f.value(c.prior_clip);
  f.ints(c.value_hidden);
  f.value(c.value_lr);
  f.value(c.discount);
  f.value(c.expectile);
  f.value(c.value_target_tau);
  f.value(int(c.value_target));
  f.value(int(c.negatives));
  f.value(c.negative_scale);
  f.value(c.negative_weight);
  f.ints(c.inverse_hidden);
  f.value(c.inverse_lr);
  f.value(c.forward_members);
  f.ints(c.forward_hidden);
  f.value(c.forward_lr);
  f.value(c.holdout_fraction);
  f.ints(c.reward_hidden);
  f.value(c.reward_lr);
  f.value(int(c.reward));
  f.value(int(c.termination));
  f.value(c.batch_size);
  f.value(c.seed);
  f.value(c.max_action);
  f.value(obs_dim);
  f.value(act_dim);
  // Generation-only options (candidates, selection, check, quantile, horizon, per_state,
  // noise, train_steps) may change on resume: a longer run continues a shorter one.
  return f.h;
}

// ---- construction ----------------------------------------------------------------------------

Augmenter::Augmenter(const HipodeConfig& config, nn::TransitionDataset data, TrueModel true_model)
    : config_(config), data_(std::move(data)), true_model_(std::move(true_model)), rng_(config.seed) {
  check_transitions(data_, "augmenter");
  obs_dim_ = data_.obs_dim;
  act_dim_ = data_.act_dim;
  if ((config_.reward == Source::kTask && !true_model_.reward) ||
      (config_.termination == Source::kTask && !true_model_.terminal))
    throw std::invalid_argument("augmenter: reward/termination 'task' needs the task's rule (none given)");
  if (config_.candidates < 1 || config_.horizon < 1 || config_.per_state < 1 || config_.batch_size < 1 ||
      config_.forward_members < 1)
    throw std::invalid_argument("augmenter: candidates, horizon, per-state, batch size and members must be >= 1");

  const std::size_t n = data_.size();
  static_cast<TransitionStats&>(stats_) = transition_stats(data_);
  // Return-to-go, backwards; an episode ends at a terminal or where the next row does not
  // start from this row's next state.
  returns_.assign(n, 0.0f);
  for (std::size_t i = n; i-- > 0;) {
    const bool terminal = data_.terminals[i] > 0.5f;
    const bool continues = !terminal && i + 1 < n &&
                           std::memcmp(&data_.next_obs[i * obs_dim_], &data_.obs[(i + 1) * obs_dim_],
                                       sizeof(float) * obs_dim_) == 0;
    returns_[i] = data_.rewards[i] + (continues ? config_.discount * returns_[i + 1] : 0.0f);
  }
  stats_.value_floor = *std::min_element(returns_.begin(), returns_.end());
  stats_.s_low = Vector::Constant(obs_dim_, INFINITY);
  stats_.s_high = Vector::Constant(obs_dim_, -INFINITY);
  for (std::size_t i = 0; i < n; ++i)
    for (int d = 0; d < obs_dim_; ++d) {
      const float z = (data_.obs[i * obs_dim_ + d] - stats_.s_mean(d)) / stats_.s_std(d);
      stats_.s_low(d) = std::min(stats_.s_low(d), z);
      stats_.s_high(d) = std::max(stats_.s_high(d), z);
    }
  for (float a : data_.actions) config_.max_action = std::max(config_.max_action, std::abs(a));

  data_hash_ = transitions_hash(data_);

  // Held-out rows for the forward-check threshold: a seeded shuffle.
  HoldoutSplit split = split_holdout(n, config_.holdout_fraction, rng_);
  holdout_rows_ = std::move(split.holdout);
  train_rows_ = std::move(split.train);

  // Networks.
  nn::CvaeSpec cvae_spec;
  cvae_spec.obs_dim = obs_dim_;
  cvae_spec.act_dim = obs_dim_;  // the CVAE's "action" is the standardized next-state delta
  cvae_spec.latent_dim = config_.latent_dim > 0 ? config_.latent_dim : 2 * obs_dim_;
  cvae_spec.hidden = config_.cvae_hidden;
  cvae_spec.max_action = 1.0f;
  cvae_spec.kl_weight = config_.cvae_kl_weight;
  cvae_spec.prior_clip = config_.prior_clip;
  cvae_spec.bounded_output = false;
  cvae_ = nn::Cvae(cvae_spec, cvae_layout_, "cvae.");
  value_ = nn::Mlp({obs_dim_, config_.value_hidden, 1}, value_layout_, "value.");
  inverse_ = nn::Mlp({2 * obs_dim_, config_.inverse_hidden, act_dim_, nn::Activation::kReLU, false,
                      nn::Activation::kTanh},
                     inverse_layout_, "inverse.");
  reward_ = nn::Mlp({2 * obs_dim_ + act_dim_, config_.reward_hidden, 1}, reward_layout_, "reward.");
  termination_ = nn::Mlp({obs_dim_, config_.reward_hidden, 1}, term_layout_, "termination.");
  nn::EnsembleSpec fspec;
  fspec.members = config_.forward_members;
  fspec.input_dim = obs_dim_ + act_dim_;
  fspec.output_dim = obs_dim_;
  fspec.hidden = config_.forward_hidden;
  forward_ = nn::EnsembleMlp(fspec, forward_layout_, "forward.");

  cvae_net_ = nn::TrainedNet(cvae_layout_, {config_.cvae_lr});
  value_net_ = nn::TrainedNet(value_layout_, {config_.value_lr});
  inverse_net_ = nn::TrainedNet(inverse_layout_, {config_.inverse_lr});
  forward_net_ = nn::TrainedNet(forward_layout_, {config_.forward_lr});
  reward_net_ = nn::TrainedNet(reward_layout_, {config_.reward_lr});
  term_net_ = nn::TrainedNet(term_layout_, {config_.reward_lr});
  cvae_.init(cvae_net_.params, rng_);
  value_.init(value_net_.params, rng_);
  inverse_.init(inverse_net_.params, rng_);
  forward_.init(forward_net_.params, rng_);
  reward_.init(reward_net_.params, rng_);
  termination_.init(term_net_.params, rng_);
  value_target_ = nn::Parameters(value_layout_, false);
  value_target_.copy_values_from(value_net_.params);
  f_in_.resize(config_.forward_members);
  f_target_.resize(config_.forward_members);
}

// ---- batches ----------------------------------------------------------------------------------

void Augmenter::sample_rows(int n, std::vector<std::size_t>& rows) {
  rows.resize(n);
  for (int i = 0; i < n; ++i) rows[i] = train_rows_[rng_.below(train_rows_.size())];
}

void Augmenter::standardize(nn::MatrixRef s) const {
  s = ((s.colwise() - stats_.s_mean).array().colwise() / stats_.s_std.array()).matrix();
}
void Augmenter::unstandardize(nn::MatrixRef s) const {
  s = ((s.array().colwise() * stats_.s_std.array()).matrix().colwise() + stats_.s_mean);
}

void Augmenter::fill(const std::vector<std::size_t>& rows) {
  const int n = static_cast<int>(rows.size());
  nn::ensure_shape(b_s_, obs_dim_, n);
  nn::ensure_shape(b_next_, obs_dim_, n);
  nn::ensure_shape(b_delta_, obs_dim_, n);
  nn::ensure_shape(b_a_, act_dim_, n);
  b_r_.resize(n);
  b_d_.resize(n);
  target_.resize(n);
  for (int i = 0; i < n; ++i) {
    const std::size_t r = rows[i];
    for (int d = 0; d < obs_dim_; ++d) {
      const float s = data_.obs[r * obs_dim_ + d], s2 = data_.next_obs[r * obs_dim_ + d];
      b_s_(d, i) = (s - stats_.s_mean(d)) / stats_.s_std(d);
      b_next_(d, i) = (s2 - stats_.s_mean(d)) / stats_.s_std(d);
      b_delta_(d, i) = (s2 - s - stats_.d_mean(d)) / stats_.d_std(d);
    }
    for (int d = 0; d < act_dim_; ++d) b_a_(d, i) = data_.actions[r * act_dim_ + d];
    b_r_(i) = data_.rewards[r];
    b_d_(i) = data_.terminals[r];
    target_(i) = returns_[r];
  }
}

// ---- training ---------------------------------------------------------------------------------

TrainLog Augmenter::train_step() {
  TrainLog log;
  const int n = config_.batch_size;
  const float inv_n = 1.0f / static_cast<float>(n);
  const bool full = config_.method == Method::kHipode;
  Lap lap;
  sample_rows(n, rows_);
  fill(rows_);
  lap(seconds_.batches);

  // ---- value: expectile regression L = mean |tau - 1(u < 0)| u^2, u = y - V(s), with
  // y = r + g (1 - d) V'(s') (kTd) or y = the return-to-go filled by fill() (kReturn) ----
  if (config_.value_target == ValueTarget::kTd) {
    b_next_v_ = value_.forward(value_target_, value_next_ws_, b_next_);
    target_ = b_r_ + (config_.discount * (1.0f - b_d_.array()) * b_next_v_.array()).matrix();
  }
  const Matrix& v = value_.forward(value_net_.params, value_ws_, b_s_);
  adv_ = target_ - v;
  weight_ = (adv_.array() < 0.0f).select(1.0f - config_.expectile, RowVector::Constant(n, config_.expectile));
  log.value_loss = nn::mean_in_double(weight_.array() * adv_.array().square());
  log.value_mean = nn::mean(v);
  dv_ = (-2.0f * inv_n) * (weight_.array() * adv_.array()).matrix();
  value_net_.params.zero_grad();
  value_.backward(value_net_.params, value_ws_, dv_, nullptr);
  if (config_.negatives != NegativeSampling::kNone && config_.negative_weight > 0) {
    nn::ensure_shape(b_neg_, obs_dim_, n);
    if (config_.negatives == NegativeSampling::kGaussian) {
      rng_.fill_normal(b_neg_);
      b_neg_ = b_s_ + config_.negative_scale * b_neg_;
    } else {
      for (int i = 0; i < n; ++i)
        for (int d = 0; d < obs_dim_; ++d)
          b_neg_(d, i) = rng_.uniform(stats_.s_low(d) - config_.negative_scale, stats_.s_high(d) + config_.negative_scale);
    }
    const Matrix& vn = value_.forward(value_net_.params, value_neg_ws_, b_neg_);
    const Eigen::ArrayXXf above = vn.array() - stats_.value_floor;
    log.negative_penalty = config_.negative_weight * nn::mean_in_double(above.square());
    log.negative_value_mean = nn::mean(vn);
    const RowVector dneg = ((2.0f * config_.negative_weight * inv_n) * above).matrix();
    value_.backward(value_net_.params, value_neg_ws_, dneg, nullptr);
  }
  value_net_.adam.step(value_net_.params);
  nn::soft_update(value_target_, value_net_.params, config_.value_target_tau);
  lap(seconds_.value);

  if (full) {
    // ---- CVAE p(delta | s): recon + kl_weight KL ----
    nn::ensure_shape(noise_, cvae_.spec().latent_dim, n);
    rng_.fill_normal(noise_);
    cvae_net_.params.zero_grad();
    const nn::CvaeLosses cl = cvae_.loss(cvae_net_.params, cvae_ws_, b_s_, b_delta_, noise_, true);
    cvae_net_.adam.step(cvae_net_.params);
    log.cvae_recon = cl.recon;
    log.cvae_kl = cl.kl;
    lap(seconds_.cvae);

    // ---- inverse dynamics: mse(max_action tanh(I(s, s')), a) ----
    concat_rows(inv_in_, {b_s_, b_next_});
    const Matrix& out = inverse_.forward(inverse_net_.params, inverse_ws_, inv_in_);
    const Matrix pred = config_.max_action * out;
    log.inverse_loss = nn::mse_loss(pred, b_a_);
    nn::mse_loss_backward(grad_, pred, b_a_, config_.max_action);
    inverse_net_.params.zero_grad();
    inverse_.backward(inverse_net_.params, inverse_ws_, grad_, nullptr);
    inverse_net_.adam.step(inverse_net_.params);
    lap(seconds_.inverse);

    // ---- reward: mse on standardized rewards ----
    if (config_.reward == Source::kLearned) {
      concat_rows(rew_in_, {b_s_, b_a_, b_next_});
      const Matrix& rp = reward_.forward(reward_net_.params, reward_ws_, rew_in_);
      const RowVector rt = ((b_r_.array() - stats_.r_mean) / stats_.r_std).matrix();
      log.reward_loss = nn::mse_loss(rp, rt);
      nn::mse_loss_backward(grad_, rp, rt);
      reward_net_.params.zero_grad();
      reward_.backward(reward_net_.params, reward_ws_, grad_, nullptr);
      reward_net_.adam.step(reward_net_.params);
      lap(seconds_.reward);
    }
    // ---- termination: binary cross-entropy on T(s') logits ----
    if (config_.termination == Source::kLearned) {
      const Matrix& z = termination_.forward(term_net_.params, term_ws_, b_next_);
      const Eigen::ArrayXXf za = z.array();
      log.termination_loss = nn::mean_in_double(nn::softplus(z).array() - b_d_.array() * za);
      grad_ = ((nn::sigmoid(z).array() - b_d_.array()) * inv_n).matrix();
      term_net_.params.zero_grad();
      termination_.backward(term_net_.params, term_ws_, grad_, nullptr);
      term_net_.adam.step(term_net_.params);
      lap(seconds_.termination);
    }
    // ---- forward ensemble: Gaussian NLL of the standardized delta, one bootstrap batch each ----
    for (int k = 0; k < config_.forward_members; ++k) {
      sample_rows(n, rows_);
      fill(rows_);
      concat_rows(f_in_[k], {b_s_, b_a_});
      f_target_[k] = b_delta_;
    }
    lap(seconds_.batches);
    forward_net_.params.zero_grad();
    log.forward_nll = forward_.nll(forward_net_.params, forward_ws_, f_in_, f_target_, true);
    forward_net_.adam.step(forward_net_.params);
    lap(seconds_.forward);
  }

  ++step_;
  log.step = step_;
  // Averages over log_every steps go to history().
  running_.cvae_recon += log.cvae_recon;
  running_.cvae_kl += log.cvae_kl;
  running_.value_loss += log.value_loss;
  running_.negative_penalty += log.negative_penalty;
  running_.value_mean += log.value_mean;
  running_.negative_value_mean += log.negative_value_mean;
  running_.inverse_loss += log.inverse_loss;
  running_.forward_nll += log.forward_nll;
  running_.reward_loss += log.reward_loss;
  running_.termination_loss += log.termination_loss;
  if (++running_count_ >= log_every) {
    const double k = 1.0 / running_count_;
    TrainLog avg = running_;
    avg.step = step_;
    for (double* x : {&avg.cvae_recon, &avg.cvae_kl, &avg.value_loss, &avg.negative_penalty, &avg.value_mean,
                      &avg.negative_value_mean, &avg.inverse_loss, &avg.forward_nll, &avg.reward_loss,
                      &avg.termination_loss})
      *x *= k;
    history_.push_back(avg);
    running_ = {};
    running_count_ = 0;
  }
  return log;
}

// ---- checks and values --------------------------------------------------------------------------

RowVector Augmenter::value(ConstMatrixRef raw_states) {
  Matrix s = raw_states;
  standardize(s);
  return value_.forward(value_net_.params, value_ws_, s);
}

RowVector Augmenter::forward_error(ConstMatrixRef raw_s, ConstMatrixRef a, ConstMatrixRef raw_next) {
  Matrix s = raw_s;
  standardize(s);
  Matrix delta = (((raw_next - raw_s).colwise() - stats_.d_mean).array().colwise() / stats_.d_std.array()).matrix();
  concat_rows(inv_in_, {s, a});
  Matrix mean = Matrix::Zero(obs_dim_, s.cols());
  for (int k = 0; k < config_.forward_members; ++k) {
    forward_.forward(forward_net_.params, forward_ws_, k, inv_in_);
    mean += forward_ws_.mean[k];
  }
  mean /= static_cast<float>(config_.forward_members);
  // Each column's squared norm in nn::sum's order (Eigen's squaredNorm depends on the vector width).
  RowVector squares;
  nn::column_sums(squares, (mean - delta).cwiseAbs2());
  return (squares / static_cast<float>(obs_dim_)).cwiseSqrt();
}

void Augmenter::calibrate() {
  const std::vector<std::size_t>& rows = holdout_rows_.empty() ? train_rows_ : holdout_rows_;
  std::vector<float> errors;
  errors.reserve(rows.size());
  const std::size_t chunk = 4096;
  for (std::size_t first = 0; first < rows.size(); first += chunk) {
    const std::size_t m = std::min(chunk, rows.size() - first);
    Matrix s(obs_dim_, m), a(act_dim_, m), s2(obs_dim_, m);
    for (std::size_t i = 0; i < m; ++i) {
      const std::size_t r = rows[first + i];
      s.col(i) = Eigen::Map<const Vector>(&data_.obs[r * obs_dim_], obs_dim_);
      s2.col(i) = Eigen::Map<const Vector>(&data_.next_obs[r * obs_dim_], obs_dim_);
      a.col(i) = Eigen::Map<const Vector>(&data_.actions[r * act_dim_], act_dim_);
    }
    const RowVector e = forward_error(s, a, s2);
    errors.insert(errors.end(), e.data(), e.data() + e.size());
  }
  std::sort(errors.begin(), errors.end());
  const double q = std::clamp<double>(config_.forward_quantile, 0.0, 1.0);
  diagnostics_.forward_threshold =
      errors.empty() ? INFINITY : errors[std::min(errors.size() - 1, static_cast<std::size_t>(q * (errors.size() - 1) + 0.5))];
}

HoldoutErrors Augmenter::holdout_errors() {
  HoldoutErrors e;
  const std::vector<std::size_t>& rows = holdout_rows_;
  e.rows = rows.size();
  if (rows.empty()) return e;
  std::vector<float> forward;
  for (std::size_t first = 0; first < rows.size(); first += 4096) {
    const std::vector<std::size_t> part(rows.begin() + first, rows.begin() + std::min(rows.size(), first + 4096));
    fill(part);
    const auto m = static_cast<Eigen::Index>(part.size());
    const double w = double(m) / double(rows.size());
    const Matrix zero = Matrix::Zero(cvae_.spec().latent_dim, m);
    nn::CvaeWorkspace ws;
    e.cvae_recon += w * nn::mse_loss(cvae_.decode(cvae_net_.params, ws, b_s_, zero), b_delta_);
    concat_rows(inv_in_, {b_s_, b_next_});
    const Matrix act = config_.max_action * inverse_.forward(inverse_net_.params, inverse_ws_, inv_in_);
    e.inverse_mse += w * nn::mse_loss(act, b_a_);
    if (config_.reward == Source::kLearned) {
      concat_rows(rew_in_, {b_s_, b_a_, b_next_});
      const RowVector r =
          (reward_.forward(reward_net_.params, reward_ws_, rew_in_).array() * stats_.r_std + stats_.r_mean).matrix();
      e.reward_mse += w * nn::mse_loss(r, b_r_);
    }
    const RowVector v = value_.forward(value_net_.params, value_ws_, b_s_);
    e.value_mae += w * nn::mean_in_double((v - target_).cwiseAbs());
    Matrix raw_s(obs_dim_, m), raw_next(obs_dim_, m);
    for (Eigen::Index i = 0; i < m; ++i) {
      raw_s.col(i) = Eigen::Map<const Vector>(&data_.obs[part[i] * obs_dim_], obs_dim_);
      raw_next.col(i) = Eigen::Map<const Vector>(&data_.next_obs[part[i] * obs_dim_], obs_dim_);
    }
    const RowVector fe = forward_error(raw_s, b_a_, raw_next);
    forward.insert(forward.end(), fe.data(), fe.data() + fe.size());
  }
  std::nth_element(forward.begin(), forward.begin() + forward.size() / 2, forward.end());
  e.forward_rmse = forward[forward.size() / 2];
  return e;
}

// ---- generation ----------------------------------------------------------------------------------

void Augmenter::propose_standardized(ConstMatrixRef raw_s, ConstMatrixRef s_std, int K, Matrix& cand_next) {
  // The CVAE models the standardized delta; its K samples per state become raw next states.
  nn::repeat_columns(propose_s_rep_, s_std, K);
  propose_noise_.resize(cvae_.spec().latent_dim, s_std.cols() * K);
  rng_.fill_normal(propose_noise_);
  const Matrix& delta = cvae_.decode(cvae_net_.params, propose_ws_, propose_s_rep_, propose_noise_);
  nn::repeat_columns(propose_raw_rep_, raw_s, K);
  cand_next = propose_raw_rep_ +
              ((delta.array().colwise() * stats_.d_std.array()).matrix().colwise() + stats_.d_mean);
}

Matrix Augmenter::propose(ConstMatrixRef raw_states, int K) {
  if (K < 1) throw std::invalid_argument("Augmenter::propose: K must be >= 1");
  Matrix s_std = raw_states, cand_next;
  standardize(s_std);
  propose_standardized(raw_states, s_std, K, cand_next);
  return cand_next;
}

void Augmenter::generate(std::size_t first, std::size_t count, SyntheticBatch& out) {
  if (first + count > data_.size()) throw std::out_of_range("Augmenter::generate: rows beyond the data");
  out.data.obs_dim = obs_dim_;
  out.data.act_dim = act_dim_;
  Diagnostics& dg = diagnostics_;
  nn::Rng& rng = rng_;
  auto add = [&](const float* s, const float* a, float r, const float* s2, bool d, std::size_t src, int step) {
    out.data.add(s, a, r, s2, d);
    out.source_index.push_back(static_cast<std::int64_t>(src));
    out.step.push_back(step);
  };

  if (config_.method != Method::kHipode) {
    std::vector<float> s(obs_dim_), s2(obs_dim_);
    for (int rep = 0; rep < config_.per_state; ++rep)
      for (std::size_t r = first; r < first + count; ++r) {
        const float* o = &data_.obs[r * obs_dim_];
        const float* o2 = &data_.next_obs[r * obs_dim_];
        for (int d = 0; d < obs_dim_; ++d) {
          const float eps = config_.method == Method::kStateNoise
                                ? config_.state_noise_scale * (stats_.s_std(d) - 1e-3f) * rng.normal()
                                : 0.0f;
          s[d] = o[d] + eps;
          s2[d] = o2[d] + eps;
        }
        ++dg.states;
        ++dg.proposed;
        ++dg.accepted;
        add(s.data(), &data_.actions[r * act_dim_], data_.rewards[r], s2.data(), data_.terminals[r] > 0.5f, r, 0);
        keep_sample(dg.reward_synthetic, dg.offered[4], data_.rewards[r], rng);
        keep_sample(dg.reward_real, dg.offered[5], data_.rewards[r], rng);
      }
    return;
  }

  const int K = config_.candidates;
  const std::size_t chunk = 256;
  Matrix s_std, cand_next, sel_next, act, real_next, raw_s;
  RowVector v_cand, err, r_pred, v_real;
  std::vector<std::size_t> src;
  for (int rep = 0; rep < config_.per_state; ++rep)
    for (std::size_t c0 = first; c0 < first + count; c0 += chunk) {
      const std::size_t m0 = std::min(chunk, first + count - c0);
      src.resize(m0);
      std::iota(src.begin(), src.end(), c0);
      raw_s.resize(obs_dim_, m0);
      real_next.resize(obs_dim_, m0);
      for (std::size_t i = 0; i < m0; ++i) {
        raw_s.col(i) = Eigen::Map<const Vector>(&data_.obs[src[i] * obs_dim_], obs_dim_);
        real_next.col(i) = Eigen::Map<const Vector>(&data_.next_obs[src[i] * obs_dim_], obs_dim_);
      }
      dg.states += m0;
      v_real = value(real_next);
      for (std::size_t i = 0; i < m0; ++i) {
        keep_sample(dg.value_real_next, dg.offered[3], v_real(i), rng);
        keep_sample(dg.reward_real, dg.offered[5], data_.rewards[src[i]], rng);
      }
      for (int h = 0; h < config_.horizon && !src.empty(); ++h) {
        const Eigen::Index m = static_cast<Eigen::Index>(src.size());
        s_std = raw_s;
        standardize(s_std);
        propose_standardized(raw_s, s_std, K, cand_next);
        v_cand = value(cand_next);
        sel_next.resize(obs_dim_, m);
        std::vector<float> v_sel(m);
        for (Eigen::Index i = 0; i < m; ++i) {
          Eigen::Index best = 0;
          if (config_.selection == Selection::kArgmaxValue) {
            for (int k = 1; k < K; ++k)
              if (v_cand(i * K + k) > v_cand(i * K + best)) best = k;
          } else {
            best = static_cast<Eigen::Index>(rng.below(K));
          }
          sel_next.col(i) = cand_next.col(i * K + best);
          v_sel[i] = v_cand(i * K + best);
          for (int k = 0; k < K; ++k)
            if (k != best) keep_sample(dg.value_not_selected, dg.offered[2], v_cand(i * K + k), rng);
        }
        dg.candidates += static_cast<std::uint64_t>(m) * K;
        // Action from the inverse model; standardized s, s'.
        Matrix next_std = sel_next;
        standardize(next_std);
        concat_rows(inv_in_, {s_std, next_std});
        act = (config_.max_action * inverse_.forward(inverse_net_.params, inverse_ws_, inv_in_))
                  .cwiseMax(-config_.max_action)
                  .cwiseMin(config_.max_action);
        err = forward_error(raw_s, act, sel_next);
        if (config_.reward == Source::kLearned) {
          concat_rows(rew_in_, {s_std, act, next_std});
          r_pred = (reward_.forward(reward_net_.params, reward_ws_, rew_in_).array() * stats_.r_std + stats_.r_mean)
                       .matrix();
        }
        RowVector term_logit;
        if (config_.termination == Source::kLearned)
          term_logit = termination_.forward(term_net_.params, term_ws_, next_std);

        std::vector<std::size_t> next_src;
        Matrix next_raw_s(obs_dim_, m);
        Eigen::Index alive = 0;
        for (Eigen::Index i = 0; i < m; ++i) {
          ++dg.proposed;
          const float* s = raw_s.col(i).data();
          const float* a = act.col(i).data();
          const float* s2 = sel_next.col(i).data();
          const float r = config_.reward == Source::kLearned ? r_pred(i) : true_model_.reward(s, a, s2);
          const bool d = config_.termination == Source::kLearned ? term_logit(i) > 0.0f : true_model_.terminal(s2);
          const bool finite = std::isfinite(r) && sel_next.col(i).allFinite() && act.col(i).allFinite() &&
                              std::isfinite(err(i));
          if (!finite) {
            ++dg.rejected_invalid;
            continue;
          }
          if (config_.forward_check && !forward_accepts(err(i))) {
            ++dg.rejected_forward;
            keep_sample(dg.value_rejected, dg.offered[1], v_sel[i], rng);
            continue;
          }
          ++dg.accepted;
          keep_sample(dg.value_accepted, dg.offered[0], v_sel[i], rng);
          keep_sample(dg.reward_synthetic, dg.offered[4], r, rng);
          add(s, a, r, s2, d, src[i], h);
          if (!d) {
            next_raw_s.col(alive++) = sel_next.col(i);
            next_src.push_back(src[i]);
          }
        }
        raw_s = next_raw_s.leftCols(alive);
        src = std::move(next_src);
      }
    }
}

// ---- checkpoints ------------------------------------------------------------------------------------

void Augmenter::save(const std::string& path) const {
  nn::CheckpointWriter w;
  w.add_int("config_hash", static_cast<std::int64_t>(config_hash(config_, obs_dim_, act_dim_)));
  w.add_int("data_hash", static_cast<std::int64_t>(data_hash_));
  w.add_int("total_steps", step_);
  nn::save_rng(w, "rng", rng_);
  cvae_net_.save(w, "cvae");
  value_net_.save(w, "value");
  w.add_parameters("value_target", value_target_);
  inverse_net_.save(w, "inverse");
  forward_net_.save(w, "forward");
  reward_net_.save(w, "reward");
  term_net_.save(w, "termination");
  w.write(path);
}

void Augmenter::load(const std::string& path) {
  nn::CheckpointReader r(path);
  const auto ch = static_cast<std::uint64_t>(r.read_int("config_hash"));
  if (ch != config_hash(config_, obs_dim_, act_dim_))
    throw nn::CheckpointError(fmt::format("checkpoint {}: made with other model options (config hash {:016x}, these "
                                          "options give {:016x}); use another --run-dir or the same options",
                                          path, ch, config_hash(config_, obs_dim_, act_dim_)));
  const auto dh = static_cast<std::uint64_t>(r.read_int("data_hash"));
  if (dh != data_hash_)
    throw nn::CheckpointError(fmt::format("checkpoint {}: learned from other data (data hash {:016x}, this shard's is "
                                          "{:016x}); use another --run-dir",
                                          path, dh, data_hash_));
  step_ = r.read_int("total_steps");
  nn::load_rng(r, "rng", rng_);
  cvae_net_.load(r, "cvae");
  value_net_.load(r, "value");
  r.read_parameters("value_target", value_target_);
  inverse_net_.load(r, "inverse");
  forward_net_.load(r, "forward");
  reward_net_.load(r, "reward");
  term_net_.load(r, "termination");
  history_.clear();
  running_ = {};
  running_count_ = 0;
}

}  // namespace hipode::augment
