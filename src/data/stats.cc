// Normalisation statistics (OFT BOUNDS_Q99, rlds/utils/data_utils.py): quantiles as
// np.quantile(method="linear"), std with ddof = 0 (np.std), all accumulated in double.
#include "data/stats.h"

#include <algorithm>
#include <cmath>

#include <nlohmann/json.hpp>

#include "core/error.h"

namespace muvla::data {

namespace {

using json = nlohmann::json;

// np.quantile(sorted, q) with linear interpolation, including numpy's _lerp, which computes
// from the upper end when the fraction is >= 0.5 (bit-identical for float64 inputs).
double Quantile(const std::vector<double>& sorted, double q) {
  const size_t n = sorted.size();
  double pos = q * double(n - 1);
  size_t lo = size_t(std::floor(pos));
  size_t hi = std::min(lo + 1, n - 1);
  double t = pos - double(lo);
  double a = sorted[lo], b = sorted[hi];
  double diff = b - a;
  return t >= 0.5 ? b - diff * (1.0 - t) : a + diff * t;
}

void Normalize(const DimStats& s, const float* in, float* out, size_t dims) {
  for (size_t d = 0; d < dims; ++d) {
    float x = in[d];
    if (s.mask[d]) {
      float v = 2.0f * (x - s.q01[d]) / (s.q99[d] - s.q01[d] + 1e-8f) - 1.0f;
      x = std::clamp(v, -1.0f, 1.0f);
    }
    // OFT maps unused dimensions (min == max) to 0, masked or not
    if (s.min[d] == s.max[d]) x = 0.0f;
    out[d] = x;
  }
}

void CheckDims(const DimStats& s, size_t dims, const char* what) {
  MUVLA_CHECK(s.q01.size() == dims && s.q99.size() == dims && s.min.size() == dims &&
                  s.max.size() == dims && s.mask.size() == dims,
              "NormStats: {} statistics have {} q01 / {} q99 / {} min / {} max / {} mask entries, "
              "expected {}",
              what, s.q01.size(), s.q99.size(), s.min.size(), s.max.size(), s.mask.size(), dims);
}

json DimToJson(const DimStats& s) {
  return json{{"q01", s.q01},   {"q99", s.q99}, {"min", s.min},  {"max", s.max},
              {"mean", s.mean}, {"std", s.std}, {"mask", s.mask}};
}

DimStats DimFromJson(const json& j, const std::string& where, size_t dims) {
  MUVLA_CHECK(j.is_object(), "{}: expected an object", where);
  DimStats s;
  auto floats = [&](const char* key, std::vector<float>* out) {
    auto it = j.find(key);
    MUVLA_CHECK(it != j.end() && it->is_array(), "{}.{}: missing or not an array", where, key);
    MUVLA_CHECK(it->size() == dims, "{}.{}: {} entries, expected {}", where, key, it->size(), dims);
    for (size_t i = 0; i < it->size(); ++i) {
      MUVLA_CHECK((*it)[i].is_number(), "{}.{}[{}]: expected a number, got {}", where, key, i,
                  (*it)[i].dump());
      out->push_back((*it)[i].get<float>());
    }
  };
  floats("q01", &s.q01);
  floats("q99", &s.q99);
  floats("min", &s.min);
  floats("max", &s.max);
  floats("mean", &s.mean);
  floats("std", &s.std);
  auto it = j.find("mask");
  MUVLA_CHECK(it != j.end() && it->is_array() && it->size() == dims,
              "{}.mask: missing, not an array, or not {} entries", where, dims);
  for (size_t i = 0; i < dims; ++i) {
    MUVLA_CHECK((*it)[i].is_boolean(), "{}.mask[{}]: expected true/false, got {}", where, i,
                (*it)[i].dump());
    s.mask.push_back((*it)[i].get<bool>());
  }
  return s;
}

}  // namespace

DimStats ComputeDimStats(const std::vector<std::vector<float>>& rows,
                         const std::vector<bool>& mask) {
  MUVLA_CHECK(!rows.empty(), "ComputeDimStats: no rows");
  const size_t dims = rows[0].size();
  MUVLA_CHECK(mask.size() == dims, "ComputeDimStats: mask has {} entries for {} dims", mask.size(),
              dims);
  for (size_t r = 0; r < rows.size(); ++r) {
    MUVLA_CHECK(rows[r].size() == dims, "ComputeDimStats: row {} has {} values, row 0 has {}", r,
                rows[r].size(), dims);
  }
  DimStats s;
  s.mask = mask;
  std::vector<double> column(rows.size());
  for (size_t d = 0; d < dims; ++d) {
    double sum = 0.0;
    for (size_t r = 0; r < rows.size(); ++r) {
      column[r] = rows[r][d];
      sum += column[r];
    }
    double mean = sum / double(rows.size());
    double var = 0.0;
    for (double v : column) var += (v - mean) * (v - mean);
    var /= double(rows.size());
    std::sort(column.begin(), column.end());
    s.q01.push_back(float(Quantile(column, 0.01)));
    s.q99.push_back(float(Quantile(column, 0.99)));
    s.min.push_back(float(column.front()));
    s.max.push_back(float(column.back()));
    s.mean.push_back(float(mean));
    s.std.push_back(float(std::sqrt(var)));
  }
  return s;
}

std::vector<bool> NormStats::VaryingActionDims() const {
  std::vector<bool> out(action.min.size());
  for (size_t d = 0; d < out.size(); ++d) out[d] = action.min[d] != action.max[d];
  return out;
}

void NormStats::NormalizeAction(const float* in, float* out) const {
  CheckDims(action, core::kActionDim, "action");
  Normalize(action, in, out, core::kActionDim);
}

void NormStats::UnnormalizeAction(const float* in, float* out) const {
  CheckDims(action, core::kActionDim, "action");
  for (int d = 0; d < core::kActionDim; ++d) {
    const DimStats& s = action;
    // a constant dimension was normalised to 0: restore its constant (OFT would return 0,
    // which turns e.g. an always-open raw gripper into a half-closed one)
    if (s.min[d] == s.max[d]) {
      out[d] = s.min[d];
    } else {
      out[d] = s.mask[d] ? 0.5f * (in[d] + 1.0f) * (s.q99[d] - s.q01[d] + 1e-8f) + s.q01[d] : in[d];
    }
  }
}

void NormStats::NormalizeProprio(const float* in, float* out) const {
  CheckDims(proprio, core::kProprioDim, "proprio");
  Normalize(proprio, in, out, core::kProprioDim);
}

std::string NormStats::ToJson() const {
  json entry{{"action", DimToJson(action)},
             {"proprio", DimToJson(proprio)},
             {"num_transitions", num_transitions},
             {"num_trajectories", num_trajectories}};
  json root{{key, entry}};
  return root.dump(2) + "\n";
}

NormStats NormStats::FromJson(const std::string& text, const std::string& source) {
  json root;
  try {
    root = json::parse(text);
  } catch (const json::exception& e) {
    MUVLA_FAIL("{}: normalisation statistics are not valid JSON: {}", source, e.what());
  }
  MUVLA_CHECK(root.is_object() && root.size() == 1,
              "{}: expected one object keyed by the "
              "dataset name, e.g. {{\"muvla_combined\": {{...}}}}",
              source);
  NormStats stats;
  stats.key = root.begin().key();
  const json& entry = root.begin().value();
  const std::string where = source + ": " + stats.key;
  MUVLA_CHECK(entry.is_object(), "{}: expected an object", where);
  MUVLA_CHECK(entry.contains("action"), "{}: missing 'action'", where);
  MUVLA_CHECK(entry.contains("proprio"), "{}: missing 'proprio'", where);
  stats.action = DimFromJson(entry["action"], where + ".action", core::kActionDim);
  stats.proprio = DimFromJson(entry["proprio"], where + ".proprio", core::kProprioDim);
  if (entry.contains("num_transitions")) {
    MUVLA_CHECK(entry["num_transitions"].is_number_integer(),
                "{}.num_transitions: expected an "
                "integer",
                where);
    stats.num_transitions = entry["num_transitions"].get<int64_t>();
  }
  if (entry.contains("num_trajectories")) {
    MUVLA_CHECK(entry["num_trajectories"].is_number_integer(),
                "{}.num_trajectories: expected "
                "an integer",
                where);
    stats.num_trajectories = entry["num_trajectories"].get<int64_t>();
  }
  return stats;
}

}  // namespace muvla::data
