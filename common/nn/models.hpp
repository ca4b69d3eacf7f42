// Networks used by the learners, each built from Mlp(s) registered in a caller-owned
// ParamLayout (so e.g. both critics share one flat buffer). Every model follows the same
// split: the model object is immutable shape + view indices; weights are a Parameters;
// everything mutable for one call site lives in that model's *Workspace.
// Noise for stochastic models is passed in by the caller (filled from its Rng), which
// keeps them deterministic and lets tests replay a sample exactly.
#pragma once

#include <string>
#include <vector>

#include "nn/mlp.hpp"

namespace hipode::nn {

// ---- Deterministic actor: a = max_action * tanh(mlp(s)) -------------------------------
struct ActorWorkspace {
  MlpWorkspace mlp;
  Matrix action;   // (act x B)
  Matrix dout;     // (act x B) gradient at the tanh output
};

class DeterministicActor {
 public:
  DeterministicActor() = default;
  DeterministicActor(int obs_dim, int act_dim, const std::vector<int>& hidden, float max_action,
                     ParamLayout& layout, const std::string& prefix = "actor.");
  const Mlp& mlp() const { return mlp_; }
  void init(Parameters& params, Rng& rng) const { mlp_.init(params, rng); }
  const Matrix& forward(const Parameters& params, ActorWorkspace& ws, ConstMatrixRef obs) const;
  // daction (act x B): gradient w.r.t. the last forward's action; param grads accumulate.
  void backward(Parameters& params, ActorWorkspace& ws, ConstMatrixRef daction) const;

 private:
  Mlp mlp_;
  float max_action_ = 1.0f;
};

// ---- Twin critics Q1(s,a), Q2(s,a) sharing one input and one ParamLayout ---------------
struct TwinCriticWorkspace {
  Matrix input;           // (obs + act x B) [s; a]
  MlpWorkspace q[2];
  Matrix dinput;          // (obs + act x B) scratch
  Matrix dinput_sum;      // (obs + act x B) scratch
};

class TwinCritic {
 public:
  TwinCritic() = default;
  TwinCritic(int obs_dim, int act_dim, const MlpSpec& hidden_spec, ParamLayout& layout,
             const std::string& prefix = "critic.");
  int obs_dim() const { return obs_dim_; }
  int act_dim() const { return act_dim_; }
  const Mlp& q(int k) const { return q_[k]; }
  double forward_macs_per_sample() const { return 2 * q_[0].forward_macs_per_sample(); }
  void init(Parameters& params, Rng& rng) const;
  // Evaluates Q1 and Q2 (which = -1) or only one of them (which = 0 or 1).
  // Results: ws.q[k].out.back(), each (1 x B).
  void forward(const Parameters& params, TwinCriticWorkspace& ws, ConstMatrixRef obs, ConstMatrixRef act,
               int which = -1) const;
  const Matrix& q_value(const TwinCriticWorkspace& ws, int k) const { return ws.q[k].out.back(); }
  // dq1, dq2 (1 x B); pass an empty matrix to skip a critic. daction (act x B) assigned if
  // non-null (the sum over the critics used).
  void backward(Parameters& params, TwinCriticWorkspace& ws, ConstMatrixRef dq1, ConstMatrixRef dq2,
                Matrix* daction, Mlp::Grads mode = Mlp::Grads::kAccumulate) const;

 private:
  int obs_dim_ = 0, act_dim_ = 0;
  Mlp q_[2];
};

// ---- Tanh-squashed Gaussian policy (SAC / CQL) ------------------------------------------
// mlp(s) = [mean; raw_log_std] (2 act x B); log_std = clamp(raw_log_std + log_std_offset,
// log_std_min, log_std_max); u = mean + exp(log_std) * noise; a = max_action * tanh(u);
// log_prob(a) = sum_j [ N(u_j; mean_j, std_j) - log(1 - tanh(u_j)^2) ], the second term
// computed stably as 2 (log 2 - u - softplus(-2u)) (as torch's TanhTransform).
struct TanhGaussianWorkspace {
  MlpWorkspace mlp;
  Matrix noise;        // (act x B) standard normal noise used by the last sample
  Matrix log_std;      // (act x B) after clamp
  Matrix std;          // (act x B)
  Matrix pre_tanh;     // (act x B) u
  Matrix tanh_u;       // (act x B)
  Matrix action;       // (act x B)
  RowVector log_prob;  // (1 x B)
  Matrix dout;         // (2 act x B)
};

struct TanhGaussianSpec {
  float max_action = 1.0f;
  float log_std_min = -20.0f;   // CORL CQL clamp
  float log_std_max = 2.0f;
  float log_std_offset = -1.0f; // CORL CQL policy_log_std_offset (kept fixed here)
};

class TanhGaussianPolicy {
 public:
  TanhGaussianPolicy() = default;
  TanhGaussianPolicy(int obs_dim, int act_dim, const std::vector<int>& hidden, const TanhGaussianSpec& spec,
                     ParamLayout& layout, const std::string& prefix = "policy.");
  int act_dim() const { return act_dim_; }
  const Mlp& mlp() const { return mlp_; }
  void init(Parameters& params, Rng& rng) const { mlp_.init(params, rng); }
  // Reparameterised sample with the caller's noise (act x B); fills ws.action, ws.log_prob.
  void sample(const Parameters& params, TanhGaussianWorkspace& ws, ConstMatrixRef obs, ConstMatrixRef noise) const;
  // max_action * tanh(mean), for evaluation.
  void deterministic_action(const Parameters& params, TanhGaussianWorkspace& ws, ConstMatrixRef obs,
                            Matrix& action) const;
  // Through the last sample: daction (act x B) and dlog_prob (1 x B); either may be empty.
  void backward(Parameters& params, TanhGaussianWorkspace& ws, ConstMatrixRef daction,
                const RowVector& dlog_prob) const;

 private:
  Mlp mlp_;
  int act_dim_ = 0;
  TanhGaussianSpec spec_;
};

// ---- Gaussian policy with state-independent log_std (IQL) ------------------------------
// mean = tanh(mlp(s)); log_std is a free parameter view "<prefix>log_std" (act x 1), clamped
// to [-20, 2]; log_prob of given actions (CORL IQL GaussianPolicy).
struct GaussianPolicyWorkspace {
  MlpWorkspace mlp;
  Matrix log_std;      // (act x B) broadcast of the clamped parameter
  RowVector log_prob;  // (1 x B)
  Matrix dmean;        // (act x B)
  Matrix dlog_std;     // (act x B)
};

class GaussianPolicy {
 public:
  GaussianPolicy() = default;
  GaussianPolicy(int obs_dim, int act_dim, const std::vector<int>& hidden, ParamLayout& layout,
                 const std::string& prefix = "policy.");
  const Mlp& mlp() const { return mlp_; }
  void init(Parameters& params, Rng& rng) const;  // mlp default init, log_std = 0
  // ws.log_prob (1 x B) = log N(actions | mean(obs), std)
  const RowVector& log_prob(const Parameters& params, GaussianPolicyWorkspace& ws, ConstMatrixRef obs,
                            ConstMatrixRef actions) const;
  void backward(Parameters& params, GaussianPolicyWorkspace& ws, ConstMatrixRef actions,
                const RowVector& dlog_prob) const;
  const Matrix& mean(const Parameters& params, GaussianPolicyWorkspace& ws, ConstMatrixRef obs) const {
    return mlp_.forward(params, ws.mlp, obs);
  }
  static constexpr float kLogStdMin = -20.0f, kLogStdMax = 2.0f;

 private:
  Mlp mlp_;
  int log_std_view_ = -1;
};

// ---- Conditional VAE over actions (BCQ): encoder (s,a) -> z, decoder (s,z) -> a --------
struct CvaeSpec {
  int obs_dim = 0;
  int act_dim = 0;
  int latent_dim = 0;                   // BCQ: 2 * act_dim
  std::vector<int> hidden = {750, 750};  // BCQ template
  float max_action = 1.0f;
  float kl_weight = 0.5f;               // BCQ: recon + 0.5 KL
  // BCQ clamps: encoder log_std to [-4, 15], prior samples at decode time to [-0.5, 0.5].
  float log_std_min = -4.0f, log_std_max = 15.0f, prior_clip = 0.5f;
  // true: recon = max_action * tanh(decoder) (BCQ, bounded actions); false: recon = decoder
  // output as is (unbounded targets such as standardized next-state deltas, HIPODE's p(s'|s)).
  bool bounded_output = true;
};

struct CvaeWorkspace {
  Matrix enc_input;    // (obs + act x B)
  Matrix dec_input;    // (obs + latent x B)
  MlpWorkspace encoder, decoder;
  Matrix z_mean, z_log_std, z_std, z;  // (latent x B)
  Matrix recon;        // (act x B) decoder output * max_action
  Matrix d_recon;      // (act x B)
  Matrix d_dec_input;  // (obs + latent x B)
  Matrix d_enc_out;    // (2 latent x B)
};

struct CvaeLosses {
  double recon = 0;  // mse(recon, action)
  double kl = 0;     // -0.5 mean(1 + log std^2 - mean^2 - std^2)
  double total = 0;  // recon + kl_weight * kl
};

class Cvae {
 public:
  Cvae() = default;
  Cvae(const CvaeSpec& spec, ParamLayout& layout, const std::string& prefix = "vae.");
  const CvaeSpec& spec() const { return spec_; }
  double forward_macs_per_sample() const {
    return encoder_.forward_macs_per_sample() + decoder_.forward_macs_per_sample();
  }
  void init(Parameters& params, Rng& rng) const;
  // Forward + loss with caller noise (latent x B); with grads_out = true accumulates grads.
  CvaeLosses loss(Parameters& params, CvaeWorkspace& ws, ConstMatrixRef obs, ConstMatrixRef act,
                  ConstMatrixRef noise, bool accumulate_grads) const;
  // Decode with z = clip(noise, +-prior_clip) (BCQ's sampling); result in ws.recon.
  const Matrix& decode(const Parameters& params, CvaeWorkspace& ws, ConstMatrixRef obs, ConstMatrixRef noise) const;

 private:
  CvaeSpec spec_;
  Mlp encoder_, decoder_;
};

// ---- Ensemble of Gaussian MLPs (dynamics models) --------------------------------------
// Member k: mlp_k(x) = [mean; raw_log_std] (2 out x B), log_std soft-bounded into
// [min_log_std, max_log_std] with softplus (as MBPO's learned logvar bounds, fixed here).
struct EnsembleSpec {
  int members = 5;
  int input_dim = 0;
  int output_dim = 0;
  std::vector<int> hidden = {200, 200, 200, 200};
  float max_log_std = 0.5f;
  float min_log_std = -5.0f;
};

struct EnsembleWorkspace {
  std::vector<MlpWorkspace> mlp;   // [member]
  std::vector<Matrix> mean;        // [member] (out x B)
  std::vector<Matrix> log_std;     // [member] (out x B)
  std::vector<Matrix> raw;         // [member] (out x B) raw_log_std
  RowVector log_prob;              // (1 x B) scratch
  Matrix dmean, dlog_std, dout;    // scratch
};

class EnsembleMlp {
 public:
  EnsembleMlp() = default;
  EnsembleMlp(const EnsembleSpec& spec, ParamLayout& layout, const std::string& prefix = "ensemble.");
  const EnsembleSpec& spec() const { return spec_; }
  void init(Parameters& params, Rng& rng) const;
  void forward(const Parameters& params, EnsembleWorkspace& ws, int member, ConstMatrixRef input) const;
  // Mean Gaussian negative log-likelihood over members, samples and dims; inputs/targets per
  // member (bootstrapped batches). Accumulates grads when asked.
  double nll(Parameters& params, EnsembleWorkspace& ws, const std::vector<Matrix>& inputs,
             const std::vector<Matrix>& targets, bool accumulate_grads) const;

 private:
  EnsembleSpec spec_;
  std::vector<Mlp> members_;
};

}  // namespace hipode::nn
