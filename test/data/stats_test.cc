// Tests for data/stats: quantiles against np.quantile values, normalise/unnormalise, masks,
// unused dimensions (min == max) and the JSON file.
#include "data/stats.h"

#include <cmath>

#include <gtest/gtest.h>

#include "core/error.h"

namespace muvla::data {
namespace {

std::vector<std::vector<float>> Column(const std::vector<float>& v) {
  std::vector<std::vector<float>> rows;
  for (float x : v) rows.push_back({x});
  return rows;
}

TEST(StatsTest, QuantilesMatchNumpy) {
  // np.quantile([1, 2, 3, 4, 10], [0.01, 0.99]) = [1.04, 9.76]; given out of order
  DimStats s = ComputeDimStats(Column({10, 3, 1, 4, 2}), {true});
  EXPECT_NEAR(s.q01[0], 1.04f, 1e-6);
  EXPECT_NEAR(s.q99[0], 9.76f, 1e-6);
  EXPECT_FLOAT_EQ(s.min[0], 1.0f);
  EXPECT_FLOAT_EQ(s.max[0], 10.0f);
  EXPECT_FLOAT_EQ(s.mean[0], 4.0f);
  EXPECT_NEAR(s.std[0], 3.1622776601683795, 1e-6);  // np.std, ddof = 0

  // 37 float32 values; numpy (float32 input): q01 -2.8920000171661377, q99 6.891999931335449,
  // mean 1.9081081095579508, std 2.9602208110305126
  std::vector<float> v;
  for (int i = 0; i < 37; ++i) v.push_back(float((i * 37) % 101 * 0.1 - 3.0));
  s = ComputeDimStats(Column(v), {true});
  EXPECT_FLOAT_EQ(s.q01[0], -2.8920000171661377f);
  EXPECT_FLOAT_EQ(s.q99[0], 6.891999931335449f);
  EXPECT_NEAR(s.mean[0], 1.9081081095579508, 1e-6);
  EXPECT_NEAR(s.std[0], 2.9602208110305126, 1e-6);
  EXPECT_FLOAT_EQ(s.min[0], -3.0f);
  EXPECT_FLOAT_EQ(s.max[0], 7.0f);
}

TEST(StatsTest, RejectsBadInput) {
  EXPECT_THROW(ComputeDimStats({}, {}), core::Error);
  EXPECT_THROW(ComputeDimStats({{1, 2}, {1}}, {true, true}), core::Error);
  EXPECT_THROW(ComputeDimStats({{1, 2}}, {true}), core::Error);
}

NormStats MakeStats() {
  std::vector<std::vector<float>> actions, proprio;
  for (int i = 0; i <= 100; ++i) {
    std::vector<float> a(7), p(7);
    for (int d = 0; d < 7; ++d) {
      a[d] = -1.0f + 0.02f * i * (d + 1) / 7.0f;
      p[d] = 10.0f * d + 0.5f * i;
    }
    a[5] = 0.25f;  // an unused dimension: min == max
    a[6] = i % 2 ? 1.0f : 0.0f;
    actions.push_back(a);
    proprio.push_back(p);
  }
  NormStats s;
  s.key = "unit_test";
  std::vector<bool> mask(7, true);
  mask[6] = false;
  s.action = ComputeDimStats(actions, mask);
  s.proprio = ComputeDimStats(proprio, std::vector<bool>(7, true));
  s.num_transitions = 101;
  s.num_trajectories = 1;
  return s;
}

TEST(StatsTest, NormalizeUnnormalizeRoundTrip) {
  NormStats s = MakeStats();
  float a[7] = {-0.9f, -0.95f, -0.5f, 0.0f, 0.3f, 0.25f, 1.0f};
  float n[7], back[7];
  s.NormalizeAction(a, n);
  s.UnnormalizeAction(n, back);
  for (int d = 0; d < 5; ++d) {
    float expect =
        2.0f * (a[d] - s.action.q01[d]) / (s.action.q99[d] - s.action.q01[d] + 1e-8f) - 1.0f;
    EXPECT_NEAR(n[d], std::clamp(expect, -1.0f, 1.0f), 1e-6) << d;
    if (std::fabs(expect) < 1.0f) {
      EXPECT_NEAR(back[d], a[d], 1e-5) << d;
    }
  }
  // dimension 5 never changes (min == max): normalised to 0
  EXPECT_EQ(n[5], 0.0f);
  EXPECT_NEAR(back[5], 0.25f, 1e-6);
  // gripper (mask false) passes through both ways
  EXPECT_EQ(n[6], 1.0f);
  EXPECT_EQ(back[6], 1.0f);
  float g[7] = {0, 0, 0, 0, 0, 0.25f, 0.37f};
  s.NormalizeAction(g, n);
  EXPECT_EQ(n[6], 0.37f);
}

TEST(StatsTest, NormalizeClipsAndProprioUsesBounds) {
  NormStats s = MakeStats();
  float far[7] = {5, -5, 5, -5, 5, 5, 0};
  float n[7];
  s.NormalizeAction(far, n);
  EXPECT_EQ(n[0], 1.0f);
  EXPECT_EQ(n[1], -1.0f);
  float p[7], pn[7];
  for (int d = 0; d < 7; ++d) p[d] = s.proprio.q01[d];
  s.NormalizeProprio(p, pn);
  for (int d = 0; d < 7; ++d) EXPECT_NEAR(pn[d], -1.0f, 1e-5);
  for (int d = 0; d < 7; ++d) p[d] = s.proprio.q99[d];
  s.NormalizeProprio(p, pn);
  for (int d = 0; d < 7; ++d) EXPECT_NEAR(pn[d], 1.0f, 1e-5);
}

TEST(StatsTest, JsonRoundTripAndErrors) {
  NormStats s = MakeStats();
  std::string json = s.ToJson();
  EXPECT_NE(json.find("\"unit_test\""), std::string::npos);
  NormStats t = NormStats::FromJson(json, "stats.json");
  EXPECT_EQ(t.key, "unit_test");
  EXPECT_EQ(t.action.q01, s.action.q01);
  EXPECT_EQ(t.action.q99, s.action.q99);
  EXPECT_EQ(t.action.std, s.action.std);
  EXPECT_EQ(t.action.mask, s.action.mask);
  EXPECT_EQ(t.proprio.max, s.proprio.max);
  EXPECT_EQ(t.num_transitions, 101);

  auto error_of = [](const std::string& text) {
    try {
      NormStats::FromJson(text, "stats.json");
    } catch (const core::Error& e) {
      return std::string(e.what());
    }
    return std::string();
  };
  std::string m = error_of("{not json");
  EXPECT_NE(m.find("stats.json"), std::string::npos) << m;
  std::string cut = json;
  size_t p = cut.find("\"q01\"");
  cut.replace(p, 5, "\"q0X\"");
  m = error_of(cut);
  EXPECT_NE(m.find("q01"), std::string::npos) << m;
  EXPECT_NE(m.find("unit_test.action"), std::string::npos) << m;
  m = error_of(R"({"a": {}, "b": {}})");
  EXPECT_NE(m.find("one object"), std::string::npos) << m;
}

}  // namespace
}  // namespace muvla::data

namespace muvla::data {
namespace {

TEST(StatsTest, ConstantUnmaskedDimensionRoundTrips) {
  // an always-open raw gripper (mask false, min == max = 1): normalised to 0 (OFT), restored
  // to its constant on the way back
  std::vector<std::vector<float>> rows;
  for (int i = 0; i < 10; ++i) rows.push_back({float(i), 0, 0, 0, 0, 0, 1.0f});
  NormStats s;
  s.action = ComputeDimStats(rows, {true, true, true, true, true, true, false});
  s.proprio = s.action;
  float a[7] = {3, 0, 0, 0, 0, 0, 1.0f}, n[7], back[7];
  s.NormalizeAction(a, n);
  EXPECT_EQ(n[6], 0.0f);
  s.UnnormalizeAction(n, back);
  EXPECT_EQ(back[6], 1.0f);
  EXPECT_NEAR(back[0], 3.0f, 1e-5);
}

}  // namespace
}  // namespace muvla::data
