// Ridge-regression probes (`muvla diagnose`'s linear probe, and the bench programs probe_memory
// and square_toy): fit on the first `train` rows, evaluate on the rest.
#pragma once

#include <algorithm>

#include <torch/torch.h>

namespace muvla::diag {

// Ridge solution of X w = Y on the first `train` rows.
inline torch::Tensor Ridge(const torch::Tensor& x, const torch::Tensor& y, int64_t train,
                           double lambda) {
  torch::Tensor a = x.slice(0, 0, train);
  return torch::linalg_solve(a.t().mm(a) + lambda * torch::eye(a.size(1)),
                             a.t().mm(y.slice(0, 0, train)));
}

// Features standardised with the statistics of the first `train` rows (so the ridge penalty
// does not depend on the feature scale, e.g. memory_write_scale), plus a bias column.
inline torch::Tensor Standardise(const torch::Tensor& x, int64_t train) {
  torch::Tensor head = x.slice(0, 0, train);
  torch::Tensor z = (x - head.mean(0)) / (head.std(0) + 1e-6);
  return torch::cat({z, torch::ones({x.size(0), 1})}, 1);
}

inline double R2(const torch::Tensor& pred, const torch::Tensor& target) {
  const double ss = (pred - target).pow(2).sum().item<double>();
  const double st = (target - target.mean()).pow(2).sum().item<double>();
  return 1.0 - ss / std::max(st, 1e-12);
}

// Held-out R² of a ridge probe from features x (n, F) to targets y (n, T): standardised
// features, fit on the first `train` rows.
inline double ProbeR2(const torch::Tensor& x, const torch::Tensor& y, int64_t train, double lambda) {
  torch::Tensor z = Standardise(x.to(torch::kFloat32), train);
  torch::Tensor pred = z.slice(0, train).mm(Ridge(z, y.to(torch::kFloat32), train, lambda));
  return R2(pred, y.slice(0, train).to(torch::kFloat32));
}

}  // namespace muvla::diag
