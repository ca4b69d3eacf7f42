// Matrix types shared by every layer. Layout is column-major features x batch:
// one sample is one column, so a Linear layer is W (out x in) * X (in x batch).
#pragma once

#include <Eigen/Core>

namespace hipode::nn {

using Matrix = Eigen::MatrixXf;                                    // column-major
using Vector = Eigen::VectorXf;
using RowVector = Eigen::RowVectorXf;
using MatrixMap = Eigen::Map<Eigen::MatrixXf>;
using ConstMatrixMap = Eigen::Map<const Eigen::MatrixXf>;
using VectorMap = Eigen::Map<Eigen::VectorXf>;
using ConstVectorMap = Eigen::Map<const Eigen::VectorXf>;
// Inputs may be blocks of a larger matrix (e.g. the action rows of a critic input).
using ConstMatrixRef = Eigen::Ref<const Eigen::MatrixXf>;
using MatrixRef = Eigen::Ref<Eigen::MatrixXf>;

// Resizes only when the shape changes, so steady-state training never allocates.
inline void ensure_shape(Matrix& m, Eigen::Index rows, Eigen::Index cols) {
  if (m.rows() != rows || m.cols() != cols) m.resize(rows, cols);
}

}  // namespace hipode::nn
