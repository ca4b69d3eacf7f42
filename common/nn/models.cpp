#include "nn/models.hpp"

#include <cmath>
#include <stdexcept>

#include "nn/losses.hpp"
#include "nn/portable_math.hpp"

namespace hipode::nn {

namespace {

// Stable softplus and logistic sigmoid of arrays (nn/portable_math.hpp).
Eigen::ArrayXXf softplus_array(const Eigen::ArrayXXf& x) { return softplus(x.matrix()).array(); }
Eigen::ArrayXXf sigmoid_array(const Eigen::ArrayXXf& x) { return sigmoid(x.matrix()).array(); }

void concat_rows(Matrix& out, ConstMatrixRef top, ConstMatrixRef bottom) {
  if (top.cols() != bottom.cols()) throw std::invalid_argument("concat_rows: batch sizes differ");
  ensure_shape(out, top.rows() + bottom.rows(), top.cols());
  out.topRows(top.rows()) = top;
  out.bottomRows(bottom.rows()) = bottom;
}

}  // namespace

// ---- DeterministicActor ---------------------------------------------------------------

DeterministicActor::DeterministicActor(int obs_dim, int act_dim, const std::vector<int>& hidden, float max_action,
                                       ParamLayout& layout, const std::string& prefix)
    : mlp_({obs_dim, hidden, act_dim, Activation::kReLU, false, Activation::kTanh}, layout, prefix),
      max_action_(max_action) {}

const Matrix& DeterministicActor::forward(const Parameters& params, ActorWorkspace& ws, ConstMatrixRef obs) const {
  const Matrix& squashed = mlp_.forward(params, ws.mlp, obs);
  ensure_shape(ws.action, squashed.rows(), squashed.cols());
  ws.action = max_action_ * squashed;
  return ws.action;
}

void DeterministicActor::backward(Parameters& params, ActorWorkspace& ws, ConstMatrixRef daction) const {
  ensure_shape(ws.dout, daction.rows(), daction.cols());
  ws.dout = max_action_ * daction;
  mlp_.backward(params, ws.mlp, ws.dout, nullptr);
}

// ---- TwinCritic -------------------------------------------------------------------------

TwinCritic::TwinCritic(int obs_dim, int act_dim, const MlpSpec& hidden_spec, ParamLayout& layout,
                       const std::string& prefix)
    : obs_dim_(obs_dim), act_dim_(act_dim) {
  MlpSpec spec = hidden_spec;
  spec.input_dim = obs_dim + act_dim;
  spec.output_dim = 1;
  spec.output_activation = Activation::kNone;
  q_[0] = Mlp(spec, layout, prefix + "q1.");
  q_[1] = Mlp(spec, layout, prefix + "q2.");
}

void TwinCritic::init(Parameters& params, Rng& rng) const {
  q_[0].init(params, rng);
  q_[1].init(params, rng);
}

void TwinCritic::forward(const Parameters& params, TwinCriticWorkspace& ws, ConstMatrixRef obs, ConstMatrixRef act,
                         int which) const {
  concat_rows(ws.input, obs, act);
  for (int k = 0; k < 2; ++k)
    if (which < 0 || which == k) q_[k].forward(params, ws.q[k], ws.input);
}

void TwinCritic::backward(Parameters& params, TwinCriticWorkspace& ws, ConstMatrixRef dq1, ConstMatrixRef dq2,
                          Matrix* daction, Mlp::Grads mode) const {
  bool first = true;
  for (int k = 0; k < 2; ++k) {
    ConstMatrixRef dq = k == 0 ? dq1 : dq2;
    if (dq.size() == 0) continue;
    q_[k].backward(params, ws.q[k], dq, daction ? &ws.dinput : nullptr, mode);
    if (!daction) continue;
    if (first) ws.dinput_sum = ws.dinput;
    else ws.dinput_sum += ws.dinput;
    first = false;
  }
  if (daction) {
    if (first) throw std::invalid_argument("TwinCritic::backward: no critic gradient given");
    *daction = ws.dinput_sum.bottomRows(act_dim_);
  }
}

// ---- TanhGaussianPolicy -----------------------------------------------------------------

TanhGaussianPolicy::TanhGaussianPolicy(int obs_dim, int act_dim, const std::vector<int>& hidden,
                                       const TanhGaussianSpec& spec, ParamLayout& layout, const std::string& prefix)
    : mlp_({obs_dim, hidden, 2 * act_dim, Activation::kReLU, false, Activation::kNone}, layout, prefix),
      act_dim_(act_dim),
      spec_(spec) {}

void TanhGaussianPolicy::sample(const Parameters& params, TanhGaussianWorkspace& ws, ConstMatrixRef obs,
                                ConstMatrixRef noise) const {
  const Matrix& out = mlp_.forward(params, ws.mlp, obs);
  const Eigen::Index b = out.cols();
  if (noise.rows() != act_dim_ || noise.cols() != b) throw std::invalid_argument("TanhGaussianPolicy: noise shape");
  ws.noise = noise;
  ws.log_std = (out.bottomRows(act_dim_).array() + spec_.log_std_offset)
                   .max(spec_.log_std_min)
                   .min(spec_.log_std_max)
                   .matrix();
  ws.std = ws.log_std;
  exp_in_place(ws.std);
  ws.pre_tanh = out.topRows(act_dim_) + ws.std.cwiseProduct(ws.noise);
  ws.tanh_u = ws.pre_tanh;
  tanh_in_place(ws.tanh_u);
  ws.action = spec_.max_action * ws.tanh_u;
  const Eigen::ArrayXXf u = ws.pre_tanh.array();
  const Eigen::ArrayXXf log_det = 2.0f * (static_cast<float>(M_LN2) - u - softplus_array(-2.0f * u));
  column_sums(ws.log_prob, (-0.5f * ws.noise.array().square() - ws.log_std.array() -
                            static_cast<float>(kHalfLog2Pi) - log_det)
                               .matrix());
}

void TanhGaussianPolicy::deterministic_action(const Parameters& params, TanhGaussianWorkspace& ws,
                                              ConstMatrixRef obs, Matrix& action) const {
  const Matrix& out = mlp_.forward(params, ws.mlp, obs);
  action = spec_.max_action * nn::tanh(out.topRows(act_dim_));
}

void TanhGaussianPolicy::backward(Parameters& params, TanhGaussianWorkspace& ws, ConstMatrixRef daction,
                                  const RowVector& dlog_prob) const {
  const Eigen::Index b = ws.action.cols();
  Eigen::ArrayXXf du = Eigen::ArrayXXf::Zero(act_dim_, b);
  Eigen::ArrayXXf dlog_std = Eigen::ArrayXXf::Zero(act_dim_, b);
  if (daction.size() != 0) du += daction.array() * spec_.max_action * (1.0f - ws.tanh_u.array().square());
  if (dlog_prob.size() != 0) {
    // d/du of -log(1 - tanh(u)^2) is 2 tanh(u); the Normal term depends on log_std only.
    du += (2.0f * ws.tanh_u.array()).rowwise() * dlog_prob.array();
    dlog_std.rowwise() -= dlog_prob.array();
  }
  dlog_std += du * ws.std.array() * ws.noise.array();
  const Matrix& out = ws.mlp.out.back();
  const Eigen::ArrayXXf shifted = out.bottomRows(act_dim_).array() + spec_.log_std_offset;
  dlog_std = (shifted > spec_.log_std_min && shifted < spec_.log_std_max).select(dlog_std, 0.0f);
  ensure_shape(ws.dout, 2 * act_dim_, b);
  ws.dout.topRows(act_dim_) = du.matrix();
  ws.dout.bottomRows(act_dim_) = dlog_std.matrix();
  mlp_.backward(params, ws.mlp, ws.dout, nullptr);
}

// ---- GaussianPolicy (IQL) -----------------------------------------------------------------

GaussianPolicy::GaussianPolicy(int obs_dim, int act_dim, const std::vector<int>& hidden, ParamLayout& layout,
                               const std::string& prefix)
    : mlp_({obs_dim, hidden, act_dim, Activation::kReLU, false, Activation::kTanh}, layout, prefix),
      log_std_view_(layout.add(prefix + "log_std", act_dim, 1)) {}

void GaussianPolicy::init(Parameters& params, Rng& rng) const {
  mlp_.init(params, rng);
  params.value(log_std_view_).setZero();
}

const RowVector& GaussianPolicy::log_prob(const Parameters& params, GaussianPolicyWorkspace& ws, ConstMatrixRef obs,
                                          ConstMatrixRef actions) const {
  const Matrix& mean = mlp_.forward(params, ws.mlp, obs);
  const Vector log_std = params.value(log_std_view_).col(0).cwiseMax(kLogStdMin).cwiseMin(kLogStdMax);
  ws.log_std = log_std.replicate(1, mean.cols());
  gaussian_log_prob(ws.log_prob, actions, mean, ws.log_std);
  return ws.log_prob;
}

void GaussianPolicy::backward(Parameters& params, GaussianPolicyWorkspace& ws, ConstMatrixRef actions,
                              const RowVector& dlog_prob) const {
  const Matrix& mean = ws.mlp.out.back();
  gaussian_log_prob_backward(ws.dmean, ws.dlog_std, dlog_prob, actions, mean, ws.log_std);
  mlp_.backward(params, ws.mlp, ws.dmean, nullptr);
  const auto raw = params.value(log_std_view_).col(0).array();
  const Eigen::ArrayXf inside = (raw > kLogStdMin && raw < kLogStdMax).cast<float>();
  thread_local Matrix dlog_std_sum;
  dlog_std_sum.setZero(ws.dlog_std.rows(), 1);
  add_row_sums(dlog_std_sum, ws.dlog_std);
  params.grad(log_std_view_).col(0).array() += dlog_std_sum.col(0).array() * inside;
}

// ---- Cvae ---------------------------------------------------------------------------------

Cvae::Cvae(const CvaeSpec& spec, ParamLayout& layout, const std::string& prefix)
    : spec_(spec),
      encoder_({spec.obs_dim + spec.act_dim, spec.hidden, 2 * spec.latent_dim, Activation::kReLU, false,
                Activation::kNone},
               layout, prefix + "encoder."),
      decoder_({spec.obs_dim + spec.latent_dim, spec.hidden, spec.act_dim, Activation::kReLU, false,
                spec.bounded_output ? Activation::kTanh : Activation::kNone},
               layout, prefix + "decoder.") {}

void Cvae::init(Parameters& params, Rng& rng) const {
  encoder_.init(params, rng);
  decoder_.init(params, rng);
}

CvaeLosses Cvae::loss(Parameters& params, CvaeWorkspace& ws, ConstMatrixRef obs, ConstMatrixRef act,
                      ConstMatrixRef noise, bool accumulate_grads) const {
  const int latent = spec_.latent_dim;
  concat_rows(ws.enc_input, obs, act);
  const Matrix& enc = encoder_.forward(params, ws.encoder, ws.enc_input);
  ws.z_mean = enc.topRows(latent);
  ws.z_log_std = enc.bottomRows(latent).cwiseMax(spec_.log_std_min).cwiseMin(spec_.log_std_max);
  ws.z_std = ws.z_log_std;
  exp_in_place(ws.z_std);
  ws.z = ws.z_mean + ws.z_std.cwiseProduct(noise);
  concat_rows(ws.dec_input, obs, ws.z);
  const Matrix& dec = decoder_.forward(params, ws.decoder, ws.dec_input);
  ws.recon = spec_.max_action * dec;

  CvaeLosses losses;
  losses.recon = mse_loss(ws.recon, act);
  const double n = static_cast<double>(ws.z_mean.size());
  // Each term in double, summed in nn/portable_math.hpp's order.
  const Eigen::ArrayXXd kl_terms = 1.0 + 2.0 * ws.z_log_std.cast<double>().array() -
                                   ws.z_mean.cast<double>().array().square() -
                                   ws.z_std.cast<double>().array().square();
  losses.kl = -0.5 * sum(kl_terms.data(), static_cast<long>(kl_terms.size())) / n;
  losses.total = losses.recon + spec_.kl_weight * losses.kl;
  if (!accumulate_grads) return losses;

  mse_loss_backward(ws.d_recon, ws.recon, act, spec_.max_action);  // includes d(recon)/d(dec)
  decoder_.backward(params, ws.decoder, ws.d_recon, &ws.d_dec_input);
  const auto dz = ws.d_dec_input.bottomRows(latent).array();
  const float kl_scale = static_cast<float>(spec_.kl_weight / n);
  ensure_shape(ws.d_enc_out, 2 * latent, ws.z.cols());
  ws.d_enc_out.topRows(latent) = (dz + kl_scale * ws.z_mean.array()).matrix();
  const Eigen::ArrayXXf dlog_std =
      dz * ws.z_std.array() * noise.array() + kl_scale * (ws.z_std.array().square() - 1.0f);
  const auto raw = enc.bottomRows(latent).array();
  ws.d_enc_out.bottomRows(latent) =
      (raw > spec_.log_std_min && raw < spec_.log_std_max).select(dlog_std, 0.0f).matrix();
  encoder_.backward(params, ws.encoder, ws.d_enc_out, nullptr);
  return losses;
}

const Matrix& Cvae::decode(const Parameters& params, CvaeWorkspace& ws, ConstMatrixRef obs,
                           ConstMatrixRef noise) const {
  ws.z = noise.cwiseMax(-spec_.prior_clip).cwiseMin(spec_.prior_clip);
  concat_rows(ws.dec_input, obs, ws.z);
  ws.recon = spec_.max_action * decoder_.forward(params, ws.decoder, ws.dec_input);
  return ws.recon;
}

// ---- EnsembleMlp --------------------------------------------------------------------------

EnsembleMlp::EnsembleMlp(const EnsembleSpec& spec, ParamLayout& layout, const std::string& prefix) : spec_(spec) {
  for (int k = 0; k < spec.members; ++k)
    members_.emplace_back(MlpSpec{spec.input_dim, spec.hidden, 2 * spec.output_dim, Activation::kReLU, false,
                                  Activation::kNone},
                          layout, prefix + "m" + std::to_string(k) + ".");
}

void EnsembleMlp::init(Parameters& params, Rng& rng) const {
  for (const Mlp& m : members_) m.init(params, rng);
}

void EnsembleMlp::forward(const Parameters& params, EnsembleWorkspace& ws, int member, ConstMatrixRef input) const {
  const std::size_t e = members_.size();
  ws.mlp.resize(e);
  ws.mean.resize(e);
  ws.log_std.resize(e);
  ws.raw.resize(e);
  const int d = spec_.output_dim;
  const Matrix& out = members_[member].forward(params, ws.mlp[member], input);
  ws.mean[member] = out.topRows(d);
  ws.raw[member] = out.bottomRows(d);
  const Eigen::ArrayXXf upper = spec_.max_log_std - softplus_array(spec_.max_log_std - ws.raw[member].array());
  ws.log_std[member] = (spec_.min_log_std + softplus_array(upper - spec_.min_log_std)).matrix();
}

double EnsembleMlp::nll(Parameters& params, EnsembleWorkspace& ws, const std::vector<Matrix>& inputs,
                        const std::vector<Matrix>& targets, bool accumulate_grads) const {
  const int e = spec_.members;
  if (static_cast<int>(inputs.size()) != e || static_cast<int>(targets.size()) != e)
    throw std::invalid_argument("EnsembleMlp::nll: one input and target batch per member");
  double total = 0;
  for (int k = 0; k < e; ++k) {
    forward(params, ws, k, inputs[k]);
    gaussian_log_prob(ws.log_prob, targets[k], ws.mean[k], ws.log_std[k]);
    const double scale = 1.0 / (static_cast<double>(e) * targets[k].size());
    total -= sum_in_double(ws.log_prob.data(), static_cast<long>(ws.log_prob.size())) * scale;
    if (!accumulate_grads) continue;
    const RowVector dlogp = RowVector::Constant(targets[k].cols(), static_cast<float>(-scale));
    gaussian_log_prob_backward(ws.dmean, ws.dlog_std, dlogp, targets[k], ws.mean[k], ws.log_std[k]);
    const Eigen::ArrayXXf raw = ws.raw[k].array();
    const Eigen::ArrayXXf upper = spec_.max_log_std - softplus_array(spec_.max_log_std - raw);
    const Eigen::ArrayXXf draw =
        ws.dlog_std.array() * sigmoid_array(upper - spec_.min_log_std) * sigmoid_array(spec_.max_log_std - raw);
    ensure_shape(ws.dout, 2 * spec_.output_dim, raw.cols());
    ws.dout.topRows(spec_.output_dim) = ws.dmean;
    ws.dout.bottomRows(spec_.output_dim) = draw.matrix();
    members_[k].backward(params, ws.mlp[k], ws.dout, nullptr);
  }
  return total;
}

}  // namespace hipode::nn
