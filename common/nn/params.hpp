// All parameters of one network live in ONE flat float buffer; layers see them
// through named views (llm.c style). One buffer makes Adam, soft target
// updates, checkpoints and shipping weights single loops / single writes.
//
//   ParamLayout : immutable list of named (rows x cols) views and their offsets
//   Parameters  : values (+ optional grads) for one layout
#pragma once

#include <cstddef>
#include <string>
#include <vector>

#include "nn/tensor.hpp"

namespace hipode::nn {

struct TensorView {
  std::string name;
  int rows = 0;
  int cols = 0;
  std::size_t offset = 0;  // in floats, from the start of the buffer
  std::size_t size() const { return static_cast<std::size_t>(rows) * cols; }
};

class ParamLayout {
 public:
  // Returns the view's index. Offsets are padded to 16 floats (64 bytes) so every
  // view starts on a cache line and AVX-512 loads are aligned.
  int add(const std::string& name, int rows, int cols);
  const std::vector<TensorView>& views() const { return views_; }
  const TensorView& view(int index) const { return views_[index]; }
  int find(const std::string& name) const;  // -1 if absent
  std::size_t size() const { return size_; }  // floats, including padding
  bool operator==(const ParamLayout& other) const;
  std::string describe() const;  // "actor.l0.weight 256x11, ..." for error messages

 private:
  std::vector<TensorView> views_;
  std::size_t size_ = 0;
};

class Parameters {
 public:
  Parameters() = default;
  // with_grads=false for target networks and inference copies.
  explicit Parameters(ParamLayout layout, bool with_grads = true);

  const ParamLayout& layout() const { return layout_; }
  bool has_grads() const { return grads_.size() == values_.size(); }

  Vector& values() { return values_; }             // (layout.size())
  const Vector& values() const { return values_; }
  Vector& grads() { return grads_; }               // (layout.size()) or empty
  const Vector& grads() const { return grads_; }

  MatrixMap value(int view) { return map(values_, view); }
  ConstMatrixMap value(int view) const { return cmap(values_, view); }
  MatrixMap grad(int view) { return map(grads_, view); }
  ConstMatrixMap grad(int view) const { return cmap(grads_, view); }

  void zero_grad() { grads_.setZero(); }
  // Values only; grads are not copied (target networks have none).
  void copy_values_from(const Parameters& other);

 private:
  MatrixMap map(Vector& buffer, int view) {
    const TensorView& v = layout_.view(view);
    return MatrixMap(buffer.data() + v.offset, v.rows, v.cols);
  }
  ConstMatrixMap cmap(const Vector& buffer, int view) const {
    const TensorView& v = layout_.view(view);
    return ConstMatrixMap(buffer.data() + v.offset, v.rows, v.cols);
  }

  ParamLayout layout_;
  Vector values_;  // (layout.size())
  Vector grads_;   // (layout.size()) or (0)
};

// target <- tau * online + (1 - tau) * target, over the whole flat buffer (Polyak).
void soft_update(Parameters& target, const Parameters& online, float tau);

}  // namespace hipode::nn
