#include "nn/params.hpp"

#include <sstream>
#include <stdexcept>

namespace hipode::nn {

namespace {
constexpr std::size_t kAlignFloats = 16;
}

int ParamLayout::add(const std::string& name, int rows, int cols) {
  if (rows <= 0 || cols <= 0) throw std::invalid_argument("ParamLayout::add: empty view " + name);
  if (find(name) >= 0) throw std::invalid_argument("ParamLayout::add: duplicate view " + name);
  TensorView view{name, rows, cols, size_};
  size_ += (view.size() + kAlignFloats - 1) / kAlignFloats * kAlignFloats;
  views_.push_back(view);
  return static_cast<int>(views_.size()) - 1;
}

int ParamLayout::find(const std::string& name) const {
  for (std::size_t i = 0; i < views_.size(); ++i)
    if (views_[i].name == name) return static_cast<int>(i);
  return -1;
}

bool ParamLayout::operator==(const ParamLayout& other) const {
  if (size_ != other.size_ || views_.size() != other.views_.size()) return false;
  for (std::size_t i = 0; i < views_.size(); ++i) {
    const TensorView& a = views_[i];
    const TensorView& b = other.views_[i];
    if (a.name != b.name || a.rows != b.rows || a.cols != b.cols || a.offset != b.offset) return false;
  }
  return true;
}

std::string ParamLayout::describe() const {
  std::ostringstream out;
  for (std::size_t i = 0; i < views_.size(); ++i)
    out << (i ? ", " : "") << views_[i].name << ' ' << views_[i].rows << 'x' << views_[i].cols;
  return out.str();
}

Parameters::Parameters(ParamLayout layout, bool with_grads)
    : layout_(std::move(layout)),
      values_(Vector::Zero(static_cast<Eigen::Index>(layout_.size()))),
      grads_(with_grads ? Vector::Zero(static_cast<Eigen::Index>(layout_.size())) : Vector()) {}

void Parameters::copy_values_from(const Parameters& other) {
  if (!(layout_ == other.layout_))
    throw std::invalid_argument("Parameters::copy_values_from: layouts differ: [" + layout_.describe() +
                                "] vs [" + other.layout_.describe() + "]");
  values_ = other.values_;
}

void soft_update(Parameters& target, const Parameters& online, float tau) {
  if (!(target.layout() == online.layout()))
    throw std::invalid_argument("soft_update: layouts differ");
  target.values() = tau * online.values() + (1.0f - tau) * target.values();
}

}  // namespace hipode::nn
