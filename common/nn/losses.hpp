// Losses return the (double) loss value and ASSIGN the gradient w.r.t. their inputs
// scaled by `scale` (so a weighted sum of losses can write straight into one buffer).
#pragma once

#include "nn/tensor.hpp"

namespace hipode::nn {

// mean over all elements of (pred - target)^2, as torch.nn.functional.mse_loss.
double mse_loss(ConstMatrixRef pred, ConstMatrixRef target);
// dpred = scale * 2 (pred - target) / numel
void mse_loss_backward(Matrix& dpred, ConstMatrixRef pred, ConstMatrixRef target, float scale = 1.0f);

constexpr double kHalfLog2Pi = 0.91893853320467274178;

// Diagonal Gaussian log-likelihood, summed over features (as Normal(...).log_prob(y).sum(0)):
// logp (1 x B) = sum_r [ -0.5 ((y - mean) / sigma)^2 - log_std - 0.5 log(2 pi) ], sigma = exp(log_std)
// y, mean, log_std (d x B)
void gaussian_log_prob(RowVector& logp, ConstMatrixRef y, ConstMatrixRef mean, ConstMatrixRef log_std);
// Given dlogp (1 x B): dmean = dlogp (y - mean) / sigma^2 ; dlog_std = dlogp (z^2 - 1).
// (dy = -dmean, left to the caller.)
void gaussian_log_prob_backward(Matrix& dmean, Matrix& dlog_std, const RowVector& dlogp, ConstMatrixRef y,
                                ConstMatrixRef mean, ConstMatrixRef log_std);

}  // namespace hipode::nn
