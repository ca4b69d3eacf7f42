// HIPODE and its two data-only baselines as SyntheticMethods (method.hpp) for hipode-augment:
// the Augmenter of hipode_augmenter.hpp behind the stage's interface, its settings, its loss log,
// its diagnostics and plots.
#include <fmt/format.h>

#include <cmath>
#include <memory>

#include "hipode/hipode_augmenter.hpp"
#include "method.hpp"
#include "method_support.hpp"
#include "plot/plot.hpp"

namespace hipode::augment {
namespace {

// Every HIPODE option a --method-option (or the hipode-augment flag of the same name) sets.
SettingTable settings_of(HipodeConfig& c) {
  SettingTable t("hipode");
  t.add("candidates", c.candidates, "K next-state candidates per state")
      .add("cvae-hidden", c.cvae_hidden, "CVAE hidden sizes")
      .add("cvae-lr", c.cvae_lr, "CVAE learning rate")
      .add("latent-dim", c.latent_dim, "CVAE latent size (0: 2 x obs dim)")
      .add("cvae-kl-weight", c.cvae_kl_weight, "CVAE KL weight")
      .add("prior-clip", c.prior_clip, "latent clip at sampling time")
      .add("value-hidden", c.value_hidden, "V hidden sizes")
      .add("value-lr", c.value_lr, "V learning rate")
      .add("value-target-tau", c.value_target_tau, "V's EMA target rate (td target)")
      .add("value-target", [&c](const std::string& v) { c.value_target = parse_value_target(v); },
           [&c] { return nlohmann::json(to_string(c.value_target)); }, "return or td")
      .add("discount", c.discount, "discount of V's target")
      .add("expectile", c.expectile, "expectile of V's regression")
      .add("negatives", [&c](const std::string& v) { c.negatives = parse_negative_sampling(v); },
           [&c] { return nlohmann::json(to_string(c.negatives)); }, "gaussian, uniform or none")
      .add("negative-scale", c.negative_scale, "negative sample spread, in state std units")
      .add("negative-weight", c.negative_weight, "L2 penalty weight on V(negatives)")
      .add("inverse-hidden", c.inverse_hidden, "inverse dynamics hidden sizes")
      .add("inverse-lr", c.inverse_lr, "inverse dynamics learning rate")
      .add("forward-members", c.forward_members, "forward ensemble size")
      .add("forward-hidden", c.forward_hidden, "forward model hidden sizes")
      .add("forward-lr", c.forward_lr, "forward ensemble learning rate")
      .add("forward-quantile", c.forward_quantile, "forward-check threshold: quantile of held-out error")
      .add("forward-check", c.forward_check, "false: keep every selected candidate")
      .add("reward-hidden", c.reward_hidden, "R(s,a,s') and T(s') hidden sizes")
      .add("reward-lr", c.reward_lr, "R and T learning rate")
      .add("selection", [&c](const std::string& v) { c.selection = parse_selection(v); },
           [&c] { return nlohmann::json(to_string(c.selection)); }, "argmax-value or random (NoV)")
      .add("state-noise-scale", c.state_noise_scale, "state-noise baseline: noise std in state std units");
  return t;
}

MethodLog method_log(const TrainLog& l) {
  return {l.step,
          {{"cvae_recon", l.cvae_recon},
           {"cvae_kl", l.cvae_kl},
           {"value_loss", l.value_loss},
           {"negative_penalty", l.negative_penalty},
           {"value_mean", l.value_mean},
           {"negative_value_mean", l.negative_value_mean},
           {"inverse_loss", l.inverse_loss},
           {"forward_nll", l.forward_nll},
           {"reward_loss", l.reward_loss},
           {"termination_loss", l.termination_loss}}};
}

class HipodeMethod final : public SyntheticMethod {
 public:
  HipodeMethod(const HipodeConfig& config, nn::TransitionDataset data, TrueModel true_model)
      : augmenter_(config, std::move(data), std::move(true_model)) {}

  std::string name() const override { return to_string(augmenter_.config().method); }
  nlohmann::json config_json() const override { return augment::config_json(augmenter_.config()); }
  std::uint64_t config_hash() const override {
    return augment::config_hash(augmenter_.config(), augmenter_.data().obs_dim, augmenter_.data().act_dim);
  }
  std::int64_t step() const override { return augmenter_.step(); }
  std::int64_t train_steps() const override { return augmenter_.config().train_steps; }
  int log_every() const override { return augmenter_.log_every; }
  void train_step() override {
    augmenter_.train_step();
    for (; converted_ < augmenter_.history().size(); ++converted_)
      history_.push_back(method_log(augmenter_.history()[converted_]));
  }
  const std::vector<MethodLog>& history() const override { return history_; }
  void calibrate() override { augmenter_.calibrate(); }
  void generate(std::size_t first, std::size_t count, SyntheticBatch& out) override {
    augmenter_.generate(first, count, out);
  }

  nlohmann::json diagnostics() override {
    const HipodeConfig& c = augmenter_.config();
    const Diagnostics& dg = augmenter_.diagnostics();
    const HoldoutErrors holdout = augmenter_.holdout_errors();
    return {{"selection", to_string(c.selection)},
            {"forward_check", c.forward_check},
            {"states", dg.states},
            {"candidates", dg.candidates},
            {"proposed", dg.proposed},
            {"accepted", dg.accepted},
            {"rejected", dg.rejected_forward + dg.rejected_invalid},
            {"rejected_forward", dg.rejected_forward},
            {"rejected_invalid", dg.rejected_invalid},
            {"acceptance_rate", dg.acceptance_rate()},
            {"forward_threshold", dg.forward_threshold},
            {"value_lift", dg.value_lift()},
            {"value_real_next_mean", mean_of(dg.value_real_next)},
            {"value_accepted_mean", mean_of(dg.value_accepted)},
            {"value_rejected_mean", mean_of(dg.value_rejected)},
            {"value_not_selected_mean", mean_of(dg.value_not_selected)},
            {"reward_real_mean", mean_of(dg.reward_real)},
            {"reward_synthetic_mean", mean_of(dg.reward_synthetic)},
            {"holdout",
             {{"rows", holdout.rows},
              {"cvae_recon", holdout.cvae_recon},
              {"inverse_mse", holdout.inverse_mse},
              {"reward_mse", holdout.reward_mse},
              {"forward_rmse_median", holdout.forward_rmse},
              {"value_mae", holdout.value_mae}}}};
  }

  std::string summary() const override {
    const Diagnostics& dg = augmenter_.diagnostics();
    return fmt::format("{} candidates, accepted {} of {} ({:.1f}%), forward threshold {:.4f}, value lift {:+.3f}",
                       dg.candidates, dg.accepted, dg.proposed, 100 * dg.acceptance_rate(), dg.forward_threshold,
                       dg.value_lift());
  }

  void write_plots(const std::string& dir, const std::vector<MethodLog>& history,
                   const std::string& title) const override {
    const Diagnostics& d = augmenter_.diagnostics();
    if (!history.empty()) {
      auto series = [&](const char* label, const char* key) { return log_series(history, label, key); };
      plot::line_chart(dir + "/losses.png",
                       {series("cvae recon", "cvae_recon"), series("cvae kl", "cvae_kl"),
                        series("value (expectile)", "value_loss"), series("negative penalty", "negative_penalty"),
                        series("inverse", "inverse_loss"), series("reward", "reward_loss"),
                        series("termination", "termination_loss")},
                       {title + ": training losses", "gradient step", "loss (log scale)", 960, 600, true});
      plot::line_chart(dir + "/forward_and_values.png", {series("forward ensemble NLL", "forward_nll")},
                       {title + ": forward model", "gradient step", "Gaussian NLL per dim", 960, 600, false});
      plot::line_chart(dir + "/value_means.png",
                       {series("V(s) mean", "value_mean"), series("V(negatives) mean", "negative_value_mean")},
                       {title + ": value of data vs negative samples", "gradient step", "mean V", 960, 600, false});
    }
    plot::histogram_chart(dir + "/values.png",
                          {{"real next states", d.value_real_next},
                           {"selected, accepted", d.value_accepted},
                           {"selected, rejected by F", d.value_rejected},
                           {"candidates not selected", d.value_not_selected}},
                          {title + ": V of next states (cf. HIPODE Fig. 4)", "V(s')", "density"});
    plot::histogram_chart(dir + "/rewards.png", {{"real", d.reward_real}, {"synthetic", d.reward_synthetic}},
                          {title + ": rewards", "reward", "density"});
  }

  void save(const std::string& path) const override { augmenter_.save(path); }
  void load(const std::string& path) override {
    augmenter_.load(path);
    history_.clear();
    converted_ = 0;
  }

 private:
  Augmenter augmenter_;
  std::vector<MethodLog> history_;
  std::size_t converted_ = 0;
};

MethodEntry entry(Method method, const char* help) {
  return {to_string(method), help, [method](const MethodOptions& o, nn::TransitionDataset data, TrueModel tm) {
            HipodeConfig c;
            c.method = method;
            c.train_steps = o.train_steps;
            c.batch_size = o.batch_size;
            c.seed = o.seed;
            c.per_state = o.per_state;
            c.horizon = o.horizon;
            c.holdout_fraction = o.holdout_fraction;
            c.max_action = o.max_action;
            c.reward = o.reward;
            c.termination = o.termination;
            settings_of(c).apply(o.settings);
            return std::unique_ptr<SyntheticMethod>(new HipodeMethod(c, std::move(data), std::move(tm)));
          }};
}

}  // namespace

std::vector<MethodEntry> hipode_methods() {
  return {entry(Method::kHipode, "HIPODE: CVAE candidates, argmax V, inverse action, forward check (the default)"),
          entry(Method::kRepeat, "Repeat: the real transitions again (a data-only baseline)"),
          entry(Method::kStateNoise, "state noise: real transitions with Gaussian state noise (S4RL-like)")};
}

}  // namespace hipode::augment
