#include "nn/mlp.hpp"

#include <cmath>
#include <stdexcept>
#include <utility>

#include "nn/layers.hpp"
#include "nn/portable_math.hpp"

namespace hipode::nn {

Mlp::Mlp(const MlpSpec& spec, ParamLayout& layout, const std::string& prefix) : spec_(spec) {
  if (spec.input_dim <= 0 || spec.output_dim <= 0) throw std::invalid_argument("Mlp: empty input or output");
  int in = spec.input_dim;
  const int n_layers = static_cast<int>(spec.hidden.size()) + 1;
  for (int i = 0; i < n_layers; ++i) {
    const bool is_output = i == n_layers - 1;
    Layer layer;
    layer.in = in;
    layer.out = is_output ? spec.output_dim : spec.hidden[i];
    const std::string name = prefix + "l" + std::to_string(i) + ".";
    layer.weight = layout.add(name + "weight", layer.out, layer.in);
    layer.bias = layout.add(name + "bias", layer.out, 1);
    if (!is_output && spec.layer_norm) {
      layer.ln_gamma = layout.add(name + "ln_gamma", layer.out, 1);
      layer.ln_beta = layout.add(name + "ln_beta", layer.out, 1);
    }
    layer.activation = is_output ? spec.output_activation : spec.hidden_activation;
    layers_.push_back(layer);
    in = layer.out;
  }
}

double Mlp::forward_macs_per_sample() const {
  double macs = 0;
  for (const Layer& l : layers_) macs += static_cast<double>(l.in) * l.out;
  return macs;
}

void Mlp::init(Parameters& params, Rng& rng) const {
  for (const Layer& l : layers_) {
    const float bound = 1.0f / std::sqrt(static_cast<float>(l.in));
    rng.fill_uniform(params.value(l.weight), -bound, bound);
    rng.fill_uniform(params.value(l.bias), -bound, bound);
    if (l.ln_gamma >= 0) {
      params.value(l.ln_gamma).setOnes();
      params.value(l.ln_beta).setZero();
    }
  }
}

const Matrix& Mlp::forward(const Parameters& params, MlpWorkspace& ws, ConstMatrixRef input) const {
  if (input.rows() != spec_.input_dim)
    throw std::invalid_argument("Mlp::forward: input has " + std::to_string(input.rows()) + " rows, expected " +
                                std::to_string(spec_.input_dim));
  const std::size_t n = layers_.size();
  ws.out.resize(n);
  if (spec_.layer_norm) {
    ws.linear_out.resize(n);
    ws.ln_mean.resize(n);
    ws.ln_rstd.resize(n);
  }
  ws.input = input;
  for (std::size_t i = 0; i < n; ++i) {
    const Layer& l = layers_[i];
    const Matrix& x = i == 0 ? ws.input : ws.out[i - 1];
    Matrix& y = ws.out[i];
    const bool normalized = l.ln_gamma >= 0;
    if (!normalized && l.activation == Activation::kReLU) {
      linear_relu_forward(y, params.value(l.weight), params.value(l.bias), x);
      continue;
    }
    if (normalized) {
      linear_forward(ws.linear_out[i], params.value(l.weight), params.value(l.bias), x);
      layernorm_forward(y, ws.ln_mean[i], ws.ln_rstd[i], ws.linear_out[i], params.value(l.ln_gamma),
                        params.value(l.ln_beta));
    } else {
      linear_forward(y, params.value(l.weight), params.value(l.bias), x);
    }
    if (l.activation == Activation::kReLU) y = y.cwiseMax(0.0f);
    if (l.activation == Activation::kTanh) tanh_in_place(y);
  }
  return ws.out.back();
}

void Mlp::backward(Parameters& params, MlpWorkspace& ws, ConstMatrixRef dout, Matrix* dinput, Grads mode) const {
  if (dout.rows() != spec_.output_dim || dout.cols() != ws.input.cols())
    throw std::invalid_argument("Mlp::backward: dout shape does not match the last forward");
  const bool accumulate = mode == Grads::kAccumulate;
  if (accumulate && !params.has_grads()) throw std::invalid_argument("Mlp::backward: parameters have no grads");
  ws.grad = dout;
  for (int i = static_cast<int>(layers_.size()) - 1; i >= 0; --i) {
    const Layer& l = layers_[i];
    if (l.activation == Activation::kReLU) relu_backward(ws.grad, ws.out[i]);
    if (l.activation == Activation::kTanh) tanh_backward(ws.grad, ws.out[i]);
    if (l.ln_gamma >= 0) {
      // ws.grad is d(LN output); turn it into d(Linear output).
      ensure_shape(ws.ln_scratch, l.out, 2);
      MatrixMap dgamma = accumulate ? params.grad(l.ln_gamma) : MatrixMap(ws.ln_scratch.data(), l.out, 1);
      MatrixMap dbeta = accumulate ? params.grad(l.ln_beta) : MatrixMap(ws.ln_scratch.data() + l.out, l.out, 1);
      layernorm_backward(ws.grad_next, dgamma, dbeta, ws.grad, ws.linear_out[i], ws.ln_mean[i], ws.ln_rstd[i],
                         std::as_const(params).value(l.ln_gamma));
      ws.grad.swap(ws.grad_next);
    }
    const Matrix& x = i == 0 ? ws.input : ws.out[i - 1];
    if (accumulate) linear_backward_params(params.grad(l.weight), params.grad(l.bias), ws.grad, x);
    if (i > 0) {
      linear_backward_input(ws.grad_next, ws.grad, std::as_const(params).value(l.weight));
      ws.grad.swap(ws.grad_next);
    } else if (dinput) {
      linear_backward_input(*dinput, ws.grad, std::as_const(params).value(l.weight));
    }
  }
}

}  // namespace hipode::nn
