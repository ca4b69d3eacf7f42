// CABI (Lyu, Li and Lu, NeurIPS 2022, "Double Check Your State Before Trusting It:
// Confidence-Aware Bidirectional Offline Model-Based Imagination"), HIPODE's main comparator:
// rollouts in both directions from dataset states, a transition kept only when the model of the
// other direction agrees. Return plays no part (HIPODE's difference). One file, CORL-style: the
// config first, each default with its reason; registered in augmenters/method.cpp.
//
//   forward model   F(s, a)  -> [s' - s, r]   Gaussian ensemble (MBPO-like), standardized
//   backward model  B(s', a) -> [s - s', r]   the same, reversed in time
//   rollout policy  a ~ p(a | s)   forward, a BCQ VAE over the data's actions
//                   a ~ p(a | s')  backward, another
//   forward imagination   from a dataset s: a ~ p(a|s), s' ~ F (a random member); double check:
//                         s~ ~ B(s', a); kept if |s~ - s| is among the smallest keep_fraction
//   backward imagination  from a dataset s': a ~ p(a|s'), s ~ B; double check: s'~ ~ F(s, a)
//                         against s'
//   termination T(s')     learned as HIPODE's (CABI's code marks no imagined state terminal,
//                         which on hopper and walker2d keeps falls alive) or the task's rule
//
// The check's distance is the mean squared difference in standardized state units (CABI's code
// uses raw units, where hopper's velocities outweigh its angles tenfold).
#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <memory>
#include <numeric>
#include <stdexcept>

#include "method.hpp"
#include "method_support.hpp"
#include "nn/checkpoint.hpp"
#include "nn/learners/learner.hpp"
#include "nn/models.hpp"
#include "plot/plot.hpp"
#include "nn/portable_math.hpp"

namespace hipode::augment {
namespace {

using nn::Matrix;
using nn::RowVector;
using nn::Vector;

struct CabiConfig {
  // ---- bidirectional dynamics ---------------------------------------------------------------
  int members = 5;                                // CABI's code: 7 trained, the 5 best used
  std::vector<int> model_hidden = {200, 200, 200};  // as HIPODE's forward ensemble, for a like cost
  float model_lr = 1e-3f;
  // ---- rollout policies (BCQ's VAE over actions) ----------------------------------------------
  std::vector<int> vae_hidden = {256, 256};       // BCQ: 750x750, ~8x the cost on the CPU
  int latent_dim = 0;                             // 0: 2 x action dim (BCQ)
  float vae_lr = 1e-3f;                           // BCQ
  float kl_weight = 0.5f;                         // BCQ
  float prior_clip = 0.5f;                        // BCQ: z ~ clip(N(0, I), +-0.5)
  // ---- termination T(s') ------------------------------------------------------------------------
  std::vector<int> termination_hidden = {256, 256};
  float termination_lr = 3e-4f;
  // ---- imagination and the double check ----------------------------------------------------
  // CABI's `top_k`: the fraction of each step's imagined transitions kept, those the other
  // direction agrees with best. 0.25 in each direction makes 0.5 synthetic transitions per
  // real one at horizon 1, the evidence experiment's budget.
  float keep_fraction = 0.25f;
  bool backward_imagination = true;               // false: forward rollouts only (still double-checked)
  float reward_penalty = 0.0f;                    // CABI's rew_penalty x ensemble disagreement
  int chunk = 4096;                               // states ranked together by the check
};

// Every CABI setting a --method-option sets.
SettingTable settings_of(CabiConfig& c) {
  SettingTable t("cabi");
  t.add("members", c.members, "ensemble size of F and of B")
      .add("model-hidden", c.model_hidden, "hidden sizes of F and B")
      .add("vae-hidden", c.vae_hidden, "hidden sizes of the rollout policies' VAEs")
      .add("latent-dim", c.latent_dim, "VAE latent size (0: 2 x action dim)")
      .add("kl-weight", c.kl_weight, "VAE KL weight")
      .add("prior-clip", c.prior_clip, "latent clip at sampling time")
      .add("termination-hidden", c.termination_hidden, "hidden sizes of T(s')")
      .add("keep-fraction", c.keep_fraction, "fraction of each step's imagined transitions kept (CABI's top_k)")
      .add("backward-imagination", c.backward_imagination, "also roll backward from dataset next states")
      .add("reward-penalty", c.reward_penalty, "reward minus this x ensemble disagreement (MOPO-like)")
      .add("chunk", c.chunk, "states ranked together by the check");
  return t;
}

// Per-member inputs and targets of one ensemble step.
struct EnsembleBatch {
  std::vector<Matrix> in, target;
};

class Cabi final : public SyntheticMethod {
 public:
  Cabi(const MethodOptions& options, nn::TransitionDataset data, TrueModel true_model)
      : o_(options), data_(std::move(data)), true_model_(std::move(true_model)), rng_(options.seed) {
    settings_of(c_).apply(options.settings);
    check_transitions(data_, "cabi");
    od_ = data_.obs_dim;
    ad_ = data_.act_dim;
    if ((o_.reward == Source::kTask && !true_model_.reward) || (o_.termination == Source::kTask && !true_model_.terminal))
      throw std::invalid_argument("cabi: reward/termination 'task' needs the task's rule (none given)");
    if (!(c_.keep_fraction > 0 && c_.keep_fraction <= 1))
      throw std::invalid_argument("cabi: keep-fraction must lie in (0, 1]");
    if (c_.members < 1 || c_.chunk < 1 || o_.horizon < 1 || o_.per_state < 1 || o_.batch_size < 1)
      throw std::invalid_argument("cabi: members, chunk, horizon, per-state and batch size must be >= 1");

    st_ = transition_stats(data_);
    for (float a : data_.actions) o_.max_action = std::max(o_.max_action, std::abs(a));
    data_hash_ = transitions_hash(data_);
    HoldoutSplit split = split_holdout(data_.size(), o_.holdout_fraction, rng_);
    holdout_rows_ = std::move(split.holdout);
    train_rows_ = std::move(split.train);

    nn::EnsembleSpec es;
    es.members = c_.members;
    es.input_dim = od_ + ad_;
    es.output_dim = od_ + 1;  // state delta and reward
    es.hidden = c_.model_hidden;
    forward_ = nn::EnsembleMlp(es, forward_layout_, "forward.");
    backward_ = nn::EnsembleMlp(es, backward_layout_, "backward.");
    nn::CvaeSpec vs;
    vs.obs_dim = od_;
    vs.act_dim = ad_;
    vs.latent_dim = c_.latent_dim > 0 ? c_.latent_dim : 2 * ad_;
    vs.hidden = c_.vae_hidden;
    vs.max_action = o_.max_action;
    vs.kl_weight = c_.kl_weight;
    vs.prior_clip = c_.prior_clip;
    forward_policy_ = nn::Cvae(vs, forward_policy_layout_, "forward_policy.");
    backward_policy_ = nn::Cvae(vs, backward_policy_layout_, "backward_policy.");
    termination_ = nn::Mlp({od_, c_.termination_hidden, 1}, termination_layout_, "termination.");

    forward_net_ = nn::TrainedNet(forward_layout_, {c_.model_lr});
    backward_net_ = nn::TrainedNet(backward_layout_, {c_.model_lr});
    forward_policy_net_ = nn::TrainedNet(forward_policy_layout_, {c_.vae_lr});
    backward_policy_net_ = nn::TrainedNet(backward_policy_layout_, {c_.vae_lr});
    termination_net_ = nn::TrainedNet(termination_layout_, {c_.termination_lr});
    forward_.init(forward_net_.params, rng_);
    backward_.init(backward_net_.params, rng_);
    forward_policy_.init(forward_policy_net_.params, rng_);
    backward_policy_.init(backward_policy_net_.params, rng_);
    termination_.init(termination_net_.params, rng_);
    fb_.in.resize(c_.members);
    fb_.target.resize(c_.members);
    bb_.in.resize(c_.members);
    bb_.target.resize(c_.members);
  }

  // ---- identity ------------------------------------------------------------------------------
  std::string name() const override { return "cabi"; }
  nlohmann::json config_json() const override {
    CabiConfig copy = c_;
    nlohmann::json j = settings_of(copy).json();
    j["method"] = "cabi";
    j["model_lr"] = c_.model_lr;
    j["vae_lr"] = c_.vae_lr;
    j["termination_lr"] = c_.termination_lr;
    j["train_steps"] = o_.train_steps;
    j["batch_size"] = o_.batch_size;
    j["seed"] = o_.seed;
    j["per_state"] = o_.per_state;
    j["horizon"] = o_.horizon;
    j["holdout_fraction"] = o_.holdout_fraction;
    j["max_action"] = o_.max_action;
    j["reward"] = to_string(o_.reward);
    j["termination"] = to_string(o_.termination);
    return j;
  }
  std::uint64_t config_hash() const override {
    // What the trained models depend on; generation-only settings (keep fraction, directions,
    // penalty, chunk, horizon, per-state) and train_steps may change on resume.
    nlohmann::json j = config_json();
    for (const char* k : {"keep-fraction", "backward-imagination", "reward-penalty", "chunk", "horizon", "per_state",
                          "train_steps"})
      j.erase(k);
    Fnv f;
    f.text(j.dump());
    f.value(od_);
    f.value(ad_);
    return f.h;
  }

  // ---- training -----------------------------------------------------------------------------------
  std::int64_t step() const override { return step_; }
  std::int64_t train_steps() const override { return o_.train_steps; }
  int log_every() const override { return 100; }
  const std::vector<MethodLog>& history() const override { return history_; }

  void train_step() override {
    const int n = o_.batch_size;
    // Both ensembles: Gaussian NLL, one bootstrap batch per member (shared by F and B).
    for (int k = 0; k < c_.members; ++k) {
      fill(sample_rows(n));
      concat_rows(fb_.in[k], {b_s_, b_a_});
      concat_rows(fb_.target[k], {b_delta_, b_r_});
      concat_rows(bb_.in[k], {b_next_, b_a_});
      bb_.target[k].resize(od_ + 1, n);
      bb_.target[k].topRows(od_) = -b_delta_;  // (s - s' + mean delta) / std delta
      bb_.target[k].bottomRows(1) = b_r_;
    }
    forward_net_.params.zero_grad();
    const double forward_nll = forward_.nll(forward_net_.params, ws_f_, fb_.in, fb_.target, true);
    forward_net_.adam.step(forward_net_.params);
    backward_net_.params.zero_grad();
    const double backward_nll = backward_.nll(backward_net_.params, ws_b_, bb_.in, bb_.target, true);
    backward_net_.adam.step(backward_net_.params);

    // Rollout policies and termination on one more batch.
    fill(sample_rows(n));
    nn::ensure_shape(noise_, forward_policy_.spec().latent_dim, n);
    rng_.fill_normal(noise_);
    forward_policy_net_.params.zero_grad();
    const nn::CvaeLosses fl = forward_policy_.loss(forward_policy_net_.params, vae_ws_, b_s_, b_a_, noise_, true);
    forward_policy_net_.adam.step(forward_policy_net_.params);
    rng_.fill_normal(noise_);
    backward_policy_net_.params.zero_grad();
    const nn::CvaeLosses bl = backward_policy_.loss(backward_policy_net_.params, vae_ws_, b_next_, b_a_, noise_, true);
    backward_policy_net_.adam.step(backward_policy_net_.params);
    double termination_loss = 0;
    if (o_.termination == Source::kLearned) {
      const Matrix& z = termination_.forward(termination_net_.params, term_ws_, b_next_);
      const Eigen::ArrayXXf za = z.array();
      termination_loss = nn::mean_in_double(nn::softplus(za.matrix()).array() - b_d_.array() * za);
      grad_ = ((nn::sigmoid(za.matrix()).array() - b_d_.array()) / float(n)).matrix();
      termination_net_.params.zero_grad();
      termination_.backward(termination_net_.params, term_ws_, grad_, nullptr);
      termination_net_.adam.step(termination_net_.params);
    }

    ++step_;
    const double values[] = {forward_nll, backward_nll, fl.recon, fl.kl, bl.recon, bl.kl, termination_loss};
    for (int i = 0; i < 7; ++i) running_[i] += values[i];
    if (++running_count_ >= log_every()) {
      static const char* names[] = {"forward_nll", "backward_nll", "forward_policy_recon", "forward_policy_kl",
                                    "backward_policy_recon", "backward_policy_kl", "termination_loss"};
      MethodLog l;
      l.step = step_;
      for (int i = 0; i < 7; ++i) l.values.emplace_back(names[i], running_[i] / running_count_);
      history_.push_back(std::move(l));
      std::fill(std::begin(running_), std::end(running_), 0.0);
      running_count_ = 0;
    }
  }

  // ---- generation ------------------------------------------------------------------------------
  void calibrate() override {
    // A diagnostic, not a threshold (CABI ranks): how far the check puts real held-out transitions.
    const std::vector<std::size_t>& rows = holdout_rows_.empty() ? train_rows_ : holdout_rows_;
    real_distance_.clear();
    for (std::size_t first = 0; first < rows.size(); first += 4096) {
      const std::size_t m = std::min<std::size_t>(4096, rows.size() - first);
      Matrix s(od_, m), a(ad_, m), s2(od_, m);
      for (std::size_t i = 0; i < m; ++i) {
        const std::size_t r = rows[first + i];
        s.col(i) = Eigen::Map<const Vector>(&data_.obs[r * od_], od_);
        s2.col(i) = Eigen::Map<const Vector>(&data_.next_obs[r * od_], od_);
        a.col(i) = Eigen::Map<const Vector>(&data_.actions[r * ad_], ad_);
      }
      Matrix back;
      RowVector unused;
      predict(backward_, backward_net_.params, ws_b_, s2, a, -1.0f, back, unused, nullptr);
      const RowVector d = distance(back, s);
      real_distance_.insert(real_distance_.end(), d.data(), d.data() + d.size());
    }
  }

  void generate(std::size_t first, std::size_t count, SyntheticBatch& out) override {
    if (first + count > data_.size()) throw std::out_of_range("cabi: rows beyond the data");
    out.data.obs_dim = od_;
    out.data.act_dim = ad_;
    for (int rep = 0; rep < o_.per_state; ++rep)
      for (std::size_t c0 = first; c0 < first + count; c0 += std::size_t(c_.chunk)) {
        const std::size_t m = std::min<std::size_t>(std::size_t(c_.chunk), first + count - c0);
        std::vector<std::size_t> src(m);
        std::iota(src.begin(), src.end(), c0);
        states_ += m;
        imagine(src, /*forward=*/true, out);
        if (c_.backward_imagination) imagine(src, /*forward=*/false, out);
      }
  }

  // ---- reports ------------------------------------------------------------------------------
  nlohmann::json diagnostics() override {
    return {{"states", states_},
            {"proposed", proposed_},
            {"accepted", accepted_},
            {"rejected", rejected_check_ + rejected_invalid_},
            {"rejected_check", rejected_check_},
            {"rejected_invalid", rejected_invalid_},
            {"acceptance_rate", proposed_ ? double(accepted_) / double(proposed_) : 0.0},
            {"accepted_forward", accepted_direction_[0]},
            {"accepted_backward", accepted_direction_[1]},
            {"check_distance_accepted_mean", mean_of(distance_accepted_)},
            {"check_distance_rejected_mean", mean_of(distance_rejected_)},
            {"check_distance_real_mean", mean_of(real_distance_)},
            {"reward_real_mean", mean_of(reward_real_)},
            {"reward_synthetic_mean", mean_of(reward_synthetic_)},
            {"holdout", holdout_errors()}};
  }

  std::string summary() const override {
    return fmt::format("accepted {} of {} ({:.1f}%; {} forward, {} backward), check distance {:.3g} kept vs {:.3g} "
                       "dropped ({:.3g} for real transitions)",
                       accepted_, proposed_, proposed_ ? 100.0 * accepted_ / proposed_ : 0.0, accepted_direction_[0],
                       accepted_direction_[1], mean_of(distance_accepted_), mean_of(distance_rejected_),
                       mean_of(real_distance_));
  }

  void write_plots(const std::string& dir, const std::vector<MethodLog>& history,
                   const std::string& title) const override {
    if (!history.empty()) {
      auto series = [&](const char* label, const char* key) { return log_series(history, label, key); };
      plot::line_chart(dir + "/losses.png",
                       {series("forward policy recon", "forward_policy_recon"),
                        series("backward policy recon", "backward_policy_recon"),
                        series("termination", "termination_loss")},
                       {title + ": training losses", "gradient step", "loss (log scale)", 960, 600, true});
      plot::line_chart(dir + "/models.png", {series("forward F", "forward_nll"), series("backward B", "backward_nll")},
                       {title + ": dynamics ensembles", "gradient step", "Gaussian NLL per dim", 960, 600, false});
    }
    plot::histogram_chart(dir + "/check_distances.png",
                          {{"real held-out transitions", real_distance_},
                           {"imagined, kept", distance_accepted_},
                           {"imagined, dropped", distance_rejected_}},
                          {title + ": double-check distance (standardized MSE)", "distance", "density"});
    plot::histogram_chart(dir + "/rewards.png", {{"real", reward_real_}, {"synthetic", reward_synthetic_}},
                          {title + ": rewards", "reward", "density"});
  }

  // ---- checkpoints ------------------------------------------------------------------------------
  void save(const std::string& path) const override {
    nn::CheckpointWriter w;
    w.add_int("config_hash", static_cast<std::int64_t>(config_hash()));
    w.add_int("data_hash", static_cast<std::int64_t>(data_hash_));
    w.add_int("total_steps", step_);
    nn::save_rng(w, "rng", rng_);
    forward_net_.save(w, "forward");
    backward_net_.save(w, "backward");
    forward_policy_net_.save(w, "forward_policy");
    backward_policy_net_.save(w, "backward_policy");
    termination_net_.save(w, "termination");
    w.write(path);
  }

  void load(const std::string& path) override {
    nn::CheckpointReader r(path);
    const auto ch = static_cast<std::uint64_t>(r.read_int("config_hash"));
    if (ch != config_hash())
      throw nn::CheckpointError(fmt::format("checkpoint {}: made with other cabi options (config hash {:016x}, these "
                                            "give {:016x}); use another --run-dir or the same options",
                                            path, ch, config_hash()));
    const auto dh = static_cast<std::uint64_t>(r.read_int("data_hash"));
    if (dh != data_hash_)
      throw nn::CheckpointError(fmt::format("checkpoint {}: learned from other data (data hash {:016x}, this shard's "
                                            "is {:016x}); use another --run-dir",
                                            path, dh, data_hash_));
    step_ = r.read_int("total_steps");
    nn::load_rng(r, "rng", rng_);
    forward_net_.load(r, "forward");
    backward_net_.load(r, "backward");
    forward_policy_net_.load(r, "forward_policy");
    backward_policy_net_.load(r, "backward_policy");
    termination_net_.load(r, "termination");
    history_.clear();
    std::fill(std::begin(running_), std::end(running_), 0.0);
    running_count_ = 0;
  }

 private:

  const std::vector<std::size_t>& sample_rows(int n) {
    rows_.resize(n);
    for (int i = 0; i < n; ++i) rows_[i] = train_rows_[rng_.below(train_rows_.size())];
    return rows_;
  }

  // b_s, b_next (standardized), b_delta (standardized s' - s), b_a, b_r (standardized), b_d.
  void fill(const std::vector<std::size_t>& rows) {
    const int n = static_cast<int>(rows.size());
    nn::ensure_shape(b_s_, od_, n);
    nn::ensure_shape(b_next_, od_, n);
    nn::ensure_shape(b_delta_, od_, n);
    nn::ensure_shape(b_a_, ad_, n);
    b_r_.resize(n);
    b_d_.resize(n);
    for (int i = 0; i < n; ++i) {
      const std::size_t r = rows[i];
      for (int d = 0; d < od_; ++d) {
        const float s = data_.obs[r * od_ + d], s2 = data_.next_obs[r * od_ + d];
        b_s_(d, i) = (s - st_.s_mean(d)) / st_.s_std(d);
        b_next_(d, i) = (s2 - st_.s_mean(d)) / st_.s_std(d);
        b_delta_(d, i) = (s2 - s - st_.d_mean(d)) / st_.d_std(d);
      }
      for (int d = 0; d < ad_; ++d) b_a_(d, i) = data_.actions[r * ad_ + d];
      b_r_(i) = (data_.rewards[r] - st_.r_mean) / st_.r_std;
      b_d_(i) = data_.terminals[r];
    }
  }

  Matrix standardized(const Matrix& raw) const {
    return ((raw.colwise() - st_.s_mean).array().colwise() / st_.s_std.array()).matrix();
  }

  // One model step from raw states `from` and actions, forward (sign 1, F) or backward (sign -1,
  // B): `to` from a random member's Gaussian sample, `reward` in raw units; `disagreement` (if given) the ensemble
  // means' largest distance from their average (standardized delta units), CABI's uncertainty.
  void predict(const nn::EnsembleMlp& model, const nn::Parameters& params, nn::EnsembleWorkspace& ws,
               const Matrix& from, const Matrix& actions, float sign, Matrix& to, RowVector& reward,
               RowVector* disagreement) {
    const Eigen::Index m = from.cols();
    Matrix in;
    concat_rows(in, {standardized(from), actions});
    for (int k = 0; k < c_.members; ++k) model.forward(params, ws, k, in);
    Matrix sample(od_ + 1, m), eps(od_ + 1, 1);
    for (Eigen::Index i = 0; i < m; ++i) {
      const int k = static_cast<int>(rng_.below(std::uint64_t(c_.members)));
      rng_.fill_normal(eps);
      sample.col(i) = ws.mean[k].col(i) + (nn::exp(ws.log_std[k].col(i)).array() * eps.col(0).array()).matrix();
    }
    // Both models predict a standardized delta: F's of s' - s, B's of s - s' (its negative), so
    // the forward step s' - s they imply is sign x sample x std + mean.
    const Matrix step =
        ((sign * sample.topRows(od_)).array().colwise() * st_.d_std.array()).matrix().colwise() + st_.d_mean;
    to = from + sign * step;
    reward = (sample.bottomRows(1).array() * st_.r_std + st_.r_mean).matrix();
    if (disagreement) {
      Matrix avg = Matrix::Zero(od_, m);
      for (int k = 0; k < c_.members; ++k) avg += ws.mean[k].topRows(od_);
      avg /= float(c_.members);
      *disagreement = RowVector::Zero(m);
      RowVector squares;
      for (int k = 0; k < c_.members; ++k) {
        nn::column_sums(squares, (ws.mean[k].topRows(od_) - avg).cwiseAbs2());
        *disagreement = disagreement->cwiseMax(squares.cwiseSqrt());
      }
    }
  }

  // Mean squared difference of raw states a and b per column, in standardized units.
  RowVector distance(const Matrix& a, const Matrix& b) const {
    RowVector sums;
    nn::column_sums(sums, ((a - b).array().colwise() / st_.s_std.array()).square().matrix());
    return sums / static_cast<float>(a.rows());
  }

  // Rollouts of o_.horizon steps from the rows `src`: forward from their states, or backward
  // from their next states, each step double-checked by the other direction's model.
  void imagine(const std::vector<std::size_t>& rows, bool forward, SyntheticBatch& out) {
    std::vector<std::size_t> src = rows;
    Matrix at(od_, Eigen::Index(src.size()));  // where the rollouts are: s (forward) or s' (backward)
    for (std::size_t i = 0; i < src.size(); ++i) {
      const float* x = forward ? &data_.obs[src[i] * od_] : &data_.next_obs[src[i] * od_];
      at.col(Eigen::Index(i)) = Eigen::Map<const Vector>(x, od_);
      if (forward) keep_sample(reward_real_, offered_[0], data_.rewards[src[i]], rng_);
    }
    Matrix noise, actions, reached, checked;
    RowVector reward, check_reward, disagreement;
    nn::CvaeWorkspace vws;
    for (int h = 0; h < o_.horizon && !src.empty(); ++h) {
      const Eigen::Index m = at.cols();
      const nn::Cvae& policy = forward ? forward_policy_ : backward_policy_;
      const nn::Parameters& policy_params = forward ? forward_policy_net_.params : backward_policy_net_.params;
      noise.resize(policy.spec().latent_dim, m);
      rng_.fill_normal(noise);
      actions = policy.decode(policy_params, vws, standardized(at), noise);
      // The step, then its double check by the other direction.
      const bool penalize = c_.reward_penalty > 0;
      if (forward) {
        predict(forward_, forward_net_.params, ws_f_, at, actions, 1.0f, reached, reward, penalize ? &disagreement : nullptr);
        predict(backward_, backward_net_.params, ws_b_, reached, actions, -1.0f, checked, check_reward, nullptr);
      } else {
        predict(backward_, backward_net_.params, ws_b_, at, actions, -1.0f, reached, reward, penalize ? &disagreement : nullptr);
        predict(forward_, forward_net_.params, ws_f_, reached, actions, 1.0f, checked, check_reward, nullptr);
      }
      if (penalize) reward -= c_.reward_penalty * disagreement;
      const RowVector dist = distance(checked, at);
      // s and s' of each imagined transition, in time order.
      const Matrix& s = forward ? at : reached;
      const Matrix& s2 = forward ? reached : at;
      RowVector term_logit;
      if (o_.termination == Source::kLearned)
        term_logit = termination_.forward(termination_net_.params, term_ws_, standardized(s2));

      // Rank the finite ones by the check; keep the closest keep_fraction of the step.
      std::vector<Eigen::Index> order;
      for (Eigen::Index i = 0; i < m; ++i) {
        ++proposed_;
        if (std::isfinite(dist(i)) && std::isfinite(reward(i)) && reached.col(i).allFinite() &&
            actions.col(i).allFinite())
          order.push_back(i);
        else
          ++rejected_invalid_;
      }
      const std::size_t keep = std::min(order.size(), static_cast<std::size_t>(std::lround(c_.keep_fraction * m)));
      std::stable_sort(order.begin(), order.end(), [&](Eigen::Index a, Eigen::Index b) { return dist(a) < dist(b); });
      for (std::size_t j = 0; j < order.size(); ++j) {
        const Eigen::Index i = order[j];
        if (j >= keep) {
          ++rejected_check_;
          keep_sample(distance_rejected_, offered_[2], dist(i), rng_);
          continue;
        }
        const float* a = actions.col(i).data();
        const float r = o_.reward == Source::kLearned ? reward(i) : true_model_.reward(s.col(i).data(), a, s2.col(i).data());
        const bool d = o_.termination == Source::kLearned ? term_logit(i) > 0.0f : true_model_.terminal(s2.col(i).data());
        ++accepted_;
        ++accepted_direction_[forward ? 0 : 1];
        keep_sample(distance_accepted_, offered_[1], dist(i), rng_);
        keep_sample(reward_synthetic_, offered_[3], r, rng_);
        // Every imagined transition is its own episode (step 0): rollouts are not contiguous rows.
        out.data.add(s.col(i).data(), a, r, s2.col(i).data(), d);
        out.source_index.push_back(static_cast<std::int64_t>(src[i]));
        out.step.push_back(0);
      }
      // Rollouts go on from every finite state they reached (as CABI's code), not only the kept;
      // forward ones stop at a terminal state.
      std::vector<std::size_t> next_src;
      Matrix next_at(od_, m);
      Eigen::Index alive = 0;
      for (Eigen::Index i : order) {
        if (forward && (o_.termination == Source::kLearned ? term_logit(i) > 0.0f : true_model_.terminal(s2.col(i).data())))
          continue;
        next_at.col(alive++) = reached.col(i);
        next_src.push_back(src[i]);
      }
      at = next_at.leftCols(alive);
      src = std::move(next_src);
    }
  }

  nlohmann::json holdout_errors() {
    nlohmann::json j{{"rows", holdout_rows_.size()}};
    if (holdout_rows_.empty()) return j;
    double fwd = 0, bwd = 0, fpol = 0, bpol = 0;
    const double w = 1.0 / double(holdout_rows_.size());
    for (std::size_t first = 0; first < holdout_rows_.size(); first += 4096) {
      const std::vector<std::size_t> part(holdout_rows_.begin() + first,
                                          holdout_rows_.begin() + std::min(holdout_rows_.size(), first + 4096));
      fill(part);
      const auto m = static_cast<Eigen::Index>(part.size());
      Matrix in, fmean = Matrix::Zero(od_ + 1, m), bmean = Matrix::Zero(od_ + 1, m);
      concat_rows(in, {b_s_, b_a_});
      for (int k = 0; k < c_.members; ++k) {
        forward_.forward(forward_net_.params, ws_f_, k, in);
        fmean += ws_f_.mean[k];
      }
      concat_rows(in, {b_next_, b_a_});
      for (int k = 0; k < c_.members; ++k) {
        backward_.forward(backward_net_.params, ws_b_, k, in);
        bmean += ws_b_.mean[k];
      }
      fwd += w * m * nn::mean_in_double(((fmean.topRows(od_) / float(c_.members)) - b_delta_).array().square());
      bwd += w * m * nn::mean_in_double(((bmean.topRows(od_) / float(c_.members)) + b_delta_).array().square());
      const Matrix zero = Matrix::Zero(forward_policy_.spec().latent_dim, m);
      nn::CvaeWorkspace ws;
      fpol += w * m * nn::mean_in_double((forward_policy_.decode(forward_policy_net_.params, ws, b_s_, zero) - b_a_).array().square());
      bpol += w * m * nn::mean_in_double((backward_policy_.decode(backward_policy_net_.params, ws, b_next_, zero) - b_a_).array().square());
    }
    j["forward_delta_mse"] = fwd;    // standardized state-delta units, ensemble mean
    j["backward_delta_mse"] = bwd;
    j["forward_policy_mse"] = fpol;  // action units, the VAE's mode (z = 0)
    j["backward_policy_mse"] = bpol;
    return j;
  }

  MethodOptions o_;
  CabiConfig c_;
  nn::TransitionDataset data_;
  TrueModel true_model_;
  nn::Rng rng_;
  int od_ = 0, ad_ = 0;
  TransitionStats st_;
  std::uint64_t data_hash_ = 0;
  std::vector<std::size_t> train_rows_, holdout_rows_, rows_;

  nn::ParamLayout forward_layout_, backward_layout_, forward_policy_layout_, backward_policy_layout_,
      termination_layout_;
  nn::EnsembleMlp forward_, backward_;
  nn::Cvae forward_policy_, backward_policy_;
  nn::Mlp termination_;
  nn::TrainedNet forward_net_, backward_net_, forward_policy_net_, backward_policy_net_, termination_net_;

  Matrix b_s_, b_next_, b_delta_, b_a_, noise_, grad_;
  RowVector b_r_, b_d_;
  EnsembleBatch fb_, bb_;
  nn::EnsembleWorkspace ws_f_, ws_b_;
  nn::CvaeWorkspace vae_ws_;
  nn::MlpWorkspace term_ws_;

  std::int64_t step_ = 0;
  std::vector<MethodLog> history_;
  double running_[7] = {0, 0, 0, 0, 0, 0, 0};
  int running_count_ = 0;

  std::uint64_t states_ = 0, proposed_ = 0, accepted_ = 0, rejected_check_ = 0, rejected_invalid_ = 0;
  std::uint64_t accepted_direction_[2] = {0, 0};
  std::vector<float> distance_accepted_, distance_rejected_, real_distance_, reward_real_, reward_synthetic_;
  std::uint64_t offered_[4] = {0, 0, 0, 0};
};

}  // namespace

MethodEntry cabi_method() {
  return {"cabi", "CABI (Lyu et al. 2022): bidirectional rollouts kept where forward and backward models agree",
          [](const MethodOptions& o, nn::TransitionDataset data, TrueModel tm) {
            return std::unique_ptr<SyntheticMethod>(new Cabi(o, std::move(data), std::move(tm)));
          }};
}

}  // namespace hipode::augment
