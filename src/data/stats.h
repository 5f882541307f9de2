// Normalisation statistics (OFT's BOUNDS_Q99): per dimension q01/q99 (np.quantile, linear
// interpolation), plus min, max, mean, std, computed jointly over every transition of a pool
// of datasets. Normalise: x̂ = clip(2(x − q01)/(q99 − q01 + 1e-8) − 1, −1, 1) on masked dims,
// 0 where min == max, raw elsewhere. Un-normalise: x = 0.5(x̂ + 1)(q99 − q01 + 1e-8) + q01 on
// masked dims (no clip); a constant dimension (min == max) un-normalises to its constant.
// Saved as JSON next to every checkpoint.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "core/observation.h"

namespace muvla::data {

struct DimStats {
  std::vector<float> q01, q99, min, max, mean, std;
  std::vector<bool> mask;  // true = normalise this dimension
};

struct NormStats {
  std::string key = "muvla_combined";  // the pool's name, checked at checkpoint load
  DimStats action;   // kActionDim dims; gripper (dim 6) mask configurable
  DimStats proprio;  // kProprioDim dims; all masked
  int64_t num_transitions = 0;   // steps the statistics were computed over (informational)
  int64_t num_trajectories = 0;  // episodes the statistics were computed over (informational)

  // Action dimensions that vary in the data (min != max). A constant dimension un-normalises to
  // its constant whatever the model predicts, so it carries no training signal.
  std::vector<bool> VaryingActionDims() const;
  void NormalizeAction(const float* in, float* out) const;
  void UnnormalizeAction(const float* in, float* out) const;
  void NormalizeProprio(const float* in, float* out) const;
  std::string ToJson() const;
  static NormStats FromJson(const std::string& json, const std::string& source);
};

// Joint statistics over `rows` (each of length dims).
DimStats ComputeDimStats(const std::vector<std::vector<float>>& rows, const std::vector<bool>& mask);

}  // namespace muvla::data
