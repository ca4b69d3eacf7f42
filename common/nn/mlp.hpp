// Multi-layer perceptron split MuJoCo-style into three parts:
//   MlpSpec      : the shape (sizes, activations), plain data
//   Mlp          : the spec compiled against a ParamLayout (view indices), immutable
//   Parameters   : the weights (one flat buffer, possibly shared by several Mlps)
//   MlpWorkspace : per-call-site mutable state: cached activations and scratch, sized
//                  once and reused so steady-state steps never allocate
// Hidden layer: Linear -> [LayerNorm] -> activation. Output layer: Linear -> [activation].
#pragma once

#include <string>
#include <vector>

#include "nn/params.hpp"
#include "nn/rng.hpp"
#include "nn/tensor.hpp"

namespace hipode::nn {

enum class Activation { kNone, kReLU, kTanh };

struct MlpSpec {
  int input_dim = 0;
  std::vector<int> hidden;                        // widths of hidden layers, e.g. {256, 256}
  int output_dim = 0;
  Activation hidden_activation = Activation::kReLU;
  bool layer_norm = false;                        // LayerNorm after each hidden Linear
  Activation output_activation = Activation::kNone;
};

struct MlpWorkspace {
  Matrix input;                      // (input_dim x B) copy of the forward input (for dW of layer 0)
  std::vector<Matrix> linear_out;    // [layer] (out_l x B) Linear output before LayerNorm (LN only)
  std::vector<RowVector> ln_mean;    // [layer] (1 x B)
  std::vector<RowVector> ln_rstd;    // [layer] (1 x B)
  std::vector<Matrix> out;           // [layer] (out_l x B) layer output after activation
  Matrix grad;                       // (max width x B) scratch: gradient at the current layer
  Matrix grad_next;                  // (max width x B) scratch: gradient at the layer below
  Matrix ln_scratch;                 // (max width x 2) LN param grads thrown away in kInputOnly
};

class Mlp {
 public:
  Mlp() = default;
  // Registers "<prefix>l<i>.weight" (out x in), "<prefix>l<i>.bias" (out x 1) and, with
  // layer_norm, "<prefix>l<i>.ln_gamma/ln_beta" (out x 1) in `layout`.
  Mlp(const MlpSpec& spec, ParamLayout& layout, const std::string& prefix);

  const MlpSpec& spec() const { return spec_; }
  int input_dim() const { return spec_.input_dim; }
  int output_dim() const { return spec_.output_dim; }
  // Multiply-adds of one forward pass per sample (for FLOP accounting).
  double forward_macs_per_sample() const;

  // PyTorch's default nn.Linear init: kaiming_uniform(a=sqrt(5)) gives
  // U(-1/sqrt(fan_in), 1/sqrt(fan_in)) for the weight; the bias uses the same bound.
  void init(Parameters& params, Rng& rng) const;

  // Returns ws.out.back() (output_dim x B). Keeps what backward needs in ws.
  const Matrix& forward(const Parameters& params, MlpWorkspace& ws, ConstMatrixRef input) const;
  // dout (output_dim x B) is the gradient w.r.t. the last forward's output.
  // kAccumulate: parameter grads accumulate into params.grads().
  // kInputOnly : parameter grads are skipped (e.g. the critic inside the actor loss only
  //              needs dQ/da; skipping also saves the dW GEMMs).
  // dinput: if non-null, assigned the gradient w.r.t. the input (input_dim x B).
  enum class Grads { kAccumulate, kInputOnly };
  void backward(Parameters& params, MlpWorkspace& ws, ConstMatrixRef dout, Matrix* dinput,
                Grads mode = Grads::kAccumulate) const;

 private:
  struct Layer {
    int in = 0, out = 0;
    int weight = -1, bias = -1, ln_gamma = -1, ln_beta = -1;  // view indices
    Activation activation = Activation::kNone;
  };
  MlpSpec spec_;
  std::vector<Layer> layers_;
};

}  // namespace hipode::nn
