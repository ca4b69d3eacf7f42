// HIPODE (Lian et al., arXiv 2306.06329): high-return, policy-decoupled synthetic
// transitions. One file for the method, CORL-style: the config with every choice the
// paper leaves open comes first, each default with its reason (docs in augmenters/README.md).
//
//   CVAE          p(s' | s)      proposes K next-state candidates for a dataset state s
//   value         V(s)           expectile TD (POR template) + L2 penalty on negative samples
//   selection     s'* = argmax_k V(s'_k)           (NoV baseline: a random candidate)
//   inverse       a = I(s, s'*)                    (behaviour cloning of the dataset's actions)
//   reward        r = R(s, a, s'*)                 (or the task's own rule)
//   termination   d = T(s'*)                       (or the task's own rule)
//   forward check F(s, a) ~ s'* within a quantile of F's held-out error, else discarded
//
// Every network sees states standardized by the dataset mean/std; the CVAE and the forward
// ensemble predict the standardized delta (s' - s - mean_delta) / std_delta.
// As elsewhere in common/nn, a network's shape (nn::Mlp, nn::Cvae, nn::EnsembleMlp) is apart from
// its weights and optimizer state (nn::TrainedNet); Augmenter owns both, the data, RNG and diagnostics.
// hipode-augment runs it as a SyntheticMethod (hipode_method.cpp); Source, TrueModel and
// SyntheticBatch, shared by every method, are in method.hpp.
#pragma once

#include <cstdint>
#include <functional>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "nn/adam.hpp"
#include "nn/learners/learner.hpp"
#include "nn/learners/replay.hpp"
#include "nn/mlp.hpp"
#include "nn/models.hpp"
#include "method_support.hpp"

namespace hipode::augment {

enum class Method { kHipode, kRepeat, kStateNoise };       // HIPODE; Repeat; S4RL-like noise
enum class Selection { kArgmaxValue, kRandom };           // HIPODE; NoV
enum class NegativeSampling { kGaussian, kUniform, kNone };
enum class ValueTarget { kTd, kReturn };                   // r + g V'(s')  /  return-to-go of the data

struct HipodeConfig {
  Method method = Method::kHipode;
  // ---- generator: CVAE p(s'|s) -----------------------------------------------------------
  // BCQ's 750x750 template costs ~8x a 256x256 step on the CPU (common/nn/README.md, CVAE
  // 70 steps/s); 256x256 models hopper's deltas to a similar reconstruction error here.
  std::vector<int> cvae_hidden = {256, 256};
  int latent_dim = 0;                 // 0: 2 * obs_dim (BCQ's convention)
  float cvae_kl_weight = 0.5f;        // BCQ
  float cvae_lr = 1e-3f;              // BCQ's VAE learning rate
  float prior_clip = 0.5f;            // BCQ: z ~ clip(N(0, I), +-0.5) at decode time
  int candidates = 10;                // K next-state candidates per state
  // ---- value V(s) ------------------------------------------------------------------------
  std::vector<int> value_hidden = {256, 256};
  float value_lr = 3e-4f;
  float discount = 0.99f;             // POR
  float expectile = 0.7f;             // POR: in-sample, mildly optimistic over the data's s'
  float value_target_tau = 0.005f;    // POR: EMA target network
  // kTd is POR's template; with an EMA target of 0.005 and discount 0.99 the value of
  // locomotion data takes ~1e5 steps to propagate. kReturn regresses the same expectile on the
  // discounted return-to-go of the data's own episodes (found from the rows: an episode ends at
  // a terminal or where next_obs[i] != obs[i+1]; truncated tails are not bootstrapped), which
  // settles within a few thousand steps: the default for CPU budgets.
  ValueTarget value_target = ValueTarget::kReturn;
  // Negative samples: Gaussian around dataset states, sigma = negative_scale * state std
  // (so in standardized units, N(0, negative_scale^2)); uniform: the data's state box
  // widened by negative_scale * std on each side. Penalty: negative_weight *
  // mean((V(s_neg) - floor)^2), one negative per batch state, floor = the lowest return-to-go
  // in the data (the paper's "L2 penalty" pulls to 0; 0 is optimistic when rewards are
  // negative, e.g. halfcheetah-random). Where negatives overlap the data the two losses meet
  // at a value weight / (expectile + weight) of the way to the floor (0.1: 12%); far from
  // the data only the penalty acts and V -> floor.
  NegativeSampling negatives = NegativeSampling::kGaussian;
  float negative_scale = 1.0f;
  float negative_weight = 0.1f;
  // ---- inverse dynamics I(s, s') -> a ----------------------------------------------------
  std::vector<int> inverse_hidden = {256, 256};  // POR: 1024x1024 (4x+ the cost here)
  float inverse_lr = 3e-4f;
  // ---- forward ensemble F(s, a) -> s' (Gaussian NLL, MBPO-like) -------------------------
  int forward_members = 5;            // MBPO's 7 best of ... ; 5 is the common ensemble size
  std::vector<int> forward_hidden = {200, 200, 200};
  float forward_lr = 1e-3f;
  float forward_quantile = 0.9f;      // threshold: this quantile of F's error on held-out real data
  float holdout_fraction = 0.05f;     // real transitions kept out of training, for the threshold
  bool forward_check = true;          // false: the "no forward check" baseline
  // ---- reward R(s, a, s'), termination T(s') ---------------------------------------------
  std::vector<int> reward_hidden = {256, 256};
  float reward_lr = 3e-4f;
  Source reward = Source::kLearned;       // the authors: "only knowing the dataset"
  Source termination = Source::kLearned;
  // ---- training ----------------------------------------------------------------------------
  int batch_size = 256;
  std::int64_t train_steps = 20000;   // gradient steps of every model
  std::uint64_t seed = 0;
  // ---- generation ----------------------------------------------------------------------------
  Selection selection = Selection::kArgmaxValue;
  int per_state = 1;                  // synthetic transitions started from each dataset state
  int horizon = 1;                    // >1: continue from accepted s'* (short rollouts)
  float state_noise_scale = 0.01f;    // kStateNoise: eps ~ N(0, (scale * std)^2) added to s and s'
  float max_action = 1.0f;            // action bound (D4RL locomotion: [-1, 1]); widened to the data's
};

const char* to_string(Method m);
const char* to_string(Selection s);
const char* to_string(NegativeSampling n);
const char* to_string(ValueTarget t);
Method parse_method(const std::string& s);
ValueTarget parse_value_target(const std::string& s);
Selection parse_selection(const std::string& s);
NegativeSampling parse_negative_sampling(const std::string& s);
// Stable 64-bit hash of every field (checkpoints refuse a different config).
std::uint64_t config_hash(const HipodeConfig& c, int obs_dim, int act_dim);
// Every field, as config.json and the synthetic file's metadata hold it; config_from_json is the
// inverse and refuses a missing, mistyped or unknown key with std::invalid_argument naming it.
nlohmann::json config_json(const HipodeConfig& c);
HipodeConfig config_from_json(const nlohmann::json& j);

// What a user looks at (augmenters/README.md, "Diagnostics").
struct Diagnostics {
  std::uint64_t states = 0;                // start states used
  std::uint64_t candidates = 0;            // CVAE samples scored
  std::uint64_t proposed = 0;              // selected candidates that reached the forward check
  std::uint64_t accepted = 0;
  std::uint64_t rejected_forward = 0;      // failed the forward check
  std::uint64_t rejected_invalid = 0;      // non-finite output
  float forward_threshold = 0;             // in standardized delta RMS units
  // Learned V of: selected + accepted, selected but rejected by F, candidates not selected,
  // and the dataset's own next state of the same start states.
  std::vector<float> value_accepted, value_rejected, value_not_selected, value_real_next;
  std::vector<float> reward_synthetic, reward_real;
  // How many values were offered to each list above (they keep a uniform sample of <= 2^20).
  std::uint64_t offered[6] = {0, 0, 0, 0, 0, 0};
  double acceptance_rate() const { return proposed ? double(accepted) / double(proposed) : 0.0; }
  // mean V(s'* accepted) - mean V(real s'), in value units.
  double value_lift() const;
};

struct TrainLog {
  std::int64_t step = 0;
  double cvae_recon = 0, cvae_kl = 0, value_loss = 0, negative_penalty = 0, value_mean = 0,
         negative_value_mean = 0, inverse_loss = 0, forward_nll = 0, reward_loss = 0, termination_loss = 0;
};

// Seconds spent in each model's updates (sampling and batch assembly counted apart), so a
// benchmark can give steps/s per model.
struct ModelSeconds {
  double batches = 0, value = 0, cvae = 0, inverse = 0, reward = 0, termination = 0, forward = 0;
};

// Errors of the trained models on the held-out real transitions.
struct HoldoutErrors {
  std::size_t rows = 0;
  double cvae_recon = 0;        // mse of the standardized delta, decoded at z = 0 (the CVAE's mode)
  double inverse_mse = 0;       // mse of I(s, s') against the data's action
  double reward_mse = 0;        // mse of R(s, a, s') in reward units (learned reward only)
  double forward_rmse = 0;      // median forward-check error (standardized delta RMS)
  double value_mae = 0;         // mean |V(s) - return-to-go| in value units
};

class Augmenter {
 public:
  // `data` is the real data this shard learns from (raw units). Throws std::invalid_argument
  // on empty data, mismatched arrays or non-finite values (naming the row).
  Augmenter(const HipodeConfig& config, nn::TransitionDataset data, TrueModel true_model = {});

  const HipodeConfig& config() const { return config_; }
  std::int64_t step() const { return step_; }
  bool trained() const { return step_ >= config_.train_steps; }
  // One gradient step of every model (Repeat and state noise train nothing).
  TrainLog train_step();
  const std::vector<TrainLog>& history() const { return history_; }  // every `log_every` steps
  int log_every = 100;

  // After training: the forward-check threshold from the held-out transitions.
  void calibrate();
  // Generates from dataset rows [first, first + count) (training rows and held-out alike),
  // appending to `out` and to the diagnostics.
  void generate(std::size_t first, std::size_t count, SyntheticBatch& out);
  const Diagnostics& diagnostics() const { return diagnostics_; }
  const ModelSeconds& model_seconds() const { return seconds_; }
  HoldoutErrors holdout_errors();
  void reset_diagnostics() { const float t = diagnostics_.forward_threshold; diagnostics_ = {}; diagnostics_.forward_threshold = t; }
  // Generation-only options may change after training (baselines from the same models).
  void set_selection(Selection s) { config_.selection = s; }
  void set_forward_check(bool on) { config_.forward_check = on; }
  const nn::TransitionDataset& data() const { return data_; }

  // Values and checks, for tests and diagnostics (raw-unit inputs, columns are samples).
  nn::RowVector value(nn::ConstMatrixRef raw_states);
  // K next-state candidates from the CVAE for each column of raw_states (column i * K + k is
  // state i's k-th), raw units, drawn as generate() draws them (from the augmenter's RNG).
  nn::Matrix propose(nn::ConstMatrixRef raw_states, int K);
  // Forward-check error (standardized delta RMS) of (s, a, s') columns.
  nn::RowVector forward_error(nn::ConstMatrixRef raw_s, nn::ConstMatrixRef a, nn::ConstMatrixRef raw_next);
  bool forward_accepts(float error) const { return error <= diagnostics_.forward_threshold; }

  // Whole training state (networks, Adam, targets, RNG, step, history); load refuses a
  // checkpoint of another config or dataset (hash) with a CheckpointError.
  void save(const std::string& path) const;
  void load(const std::string& path);
  std::uint64_t data_hash() const { return data_hash_; }

 private:
  struct Stats : TransitionStats {
    float value_floor = 0;     // lowest return-to-go of the data, the negatives' target
    nn::Vector s_low, s_high;  // state box of the data (standardized)
  };
  void sample_rows(int n, std::vector<std::size_t>& rows);
  void fill(const std::vector<std::size_t>& rows);  // b_* matrices from rows
  void standardize(nn::MatrixRef s) const;
  void unstandardize(nn::MatrixRef s) const;
  // propose() for states already standardized (s_std is raw_s standardized).
  void propose_standardized(nn::ConstMatrixRef raw_s, nn::ConstMatrixRef s_std, int K, nn::Matrix& cand_next);

  HipodeConfig config_;
  nn::TransitionDataset data_;
  TrueModel true_model_;
  Stats stats_;
  int obs_dim_, act_dim_;
  std::vector<std::size_t> train_rows_, holdout_rows_;
  std::vector<float> returns_;  // (size) discounted return-to-go, for ValueTarget::kReturn
  std::uint64_t data_hash_ = 0;
  nn::Rng rng_;

  // networks: layouts, models, weights + Adam
  nn::ParamLayout cvae_layout_, value_layout_, inverse_layout_, forward_layout_, reward_layout_, term_layout_;
  nn::Cvae cvae_;
  nn::Mlp value_, inverse_, reward_, termination_;
  nn::EnsembleMlp forward_;
  nn::TrainedNet cvae_net_, value_net_, inverse_net_, forward_net_, reward_net_, term_net_;
  nn::Parameters value_target_;

  // training scratch
  std::vector<std::size_t> rows_;
  nn::Matrix b_s_, b_a_, b_next_, b_delta_, b_neg_, noise_, inv_in_, rew_in_, grad_;
  nn::RowVector b_r_, b_d_, b_next_v_, target_, adv_, weight_, dv_;
  std::vector<nn::Matrix> f_in_, f_target_;
  nn::CvaeWorkspace cvae_ws_;
  nn::MlpWorkspace value_ws_, value_next_ws_, value_neg_ws_, inverse_ws_, reward_ws_, term_ws_;
  nn::EnsembleWorkspace forward_ws_;
  // generation scratch (propose)
  nn::Matrix propose_s_rep_, propose_noise_, propose_raw_rep_;
  nn::CvaeWorkspace propose_ws_;

  std::int64_t step_ = 0;
  std::vector<TrainLog> history_;
  TrainLog running_;
  int running_count_ = 0;
  Diagnostics diagnostics_;
  ModelSeconds seconds_;
};

}  // namespace hipode::augment
