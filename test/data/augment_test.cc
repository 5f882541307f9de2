// Tests for data/augment: the crop-and-resize against a slow double-precision reference, the
// eval path's determinism, random-crop offsets, and jitter's brightness on a grey image.
#include "data/augment.h"

#include <cmath>
#include <vector>

#include <gtest/gtest.h>

#include "core/error.h"

namespace muvla::data {
namespace {

constexpr double kSide = 0.9486832980505138;  // sqrt(0.9)

std::vector<uint8_t> TestImage(int h, int w) {
  std::vector<uint8_t> img(size_t(h) * w * 3);
  for (int y = 0; y < h; ++y) {
    for (int x = 0; x < w; ++x) {
      for (int c = 0; c < 3; ++c)
        img[(size_t(y) * w + x) * 3 + c] = uint8_t((y * 17 + x * 29 + c * 80) % 256);
    }
  }
  return img;
}

// Slow reference of tf.image.crop_and_resize (bilinear): the output pixel (i, j) samples the
// source at y = y1 (H-1) + i (y2-y1)(H-1)/(S-1), weighting the four neighbours explicitly.
std::vector<float> ReferenceCrop(const std::vector<uint8_t>& img, int h, int w, double y1,
                                 double x1, double side, int S) {
  std::vector<float> out(3 * size_t(S) * S);
  for (int i = 0; i < S; ++i) {
    for (int j = 0; j < S; ++j) {
      double sy = y1 * (h - 1) + i * side * (h - 1) / (S - 1);
      double sx = x1 * (w - 1) + j * side * (w - 1) / (S - 1);
      int y0 = int(sy), x0 = int(sx);
      int y1i = std::min(y0 + 1, h - 1), x1i = std::min(x0 + 1, w - 1);
      double dy = sy - y0, dx = sx - x0;
      for (int c = 0; c < 3; ++c) {
        auto px = [&](int y, int x) { return double(img[(size_t(y) * w + x) * 3 + c]); };
        double v = (1 - dy) * (1 - dx) * px(y0, x0) + (1 - dy) * dx * px(y0, x1i) +
                   dy * (1 - dx) * px(y1i, x0) + dy * dx * px(y1i, x1i);
        out[(size_t(c) * S + i) * S + j] = float(v / 255.0);
      }
    }
  }
  return out;
}

void ExpectNear(const std::vector<float>& a, const std::vector<float>& b, float tol) {
  ASSERT_EQ(a.size(), b.size());
  int bad = 0;
  for (size_t i = 0; i < a.size() && bad < 5; ++i) {
    if (std::fabs(a[i] - b[i]) > tol) {
      ADD_FAILURE() << "element " << i << ": " << a[i] << " vs " << b[i];
      ++bad;
    }
  }
}

TEST(AugmentTest, EvalPathIsCentreCropAndDeterministic) {
  const int h = 20, w = 26, S = 16;
  std::vector<uint8_t> img = TestImage(h, w);
  ImageTransform tf;
  tf.out_size = S;
  std::vector<float> a(3 * S * S), b(3 * S * S);
  TransformImage(img.data(), h, w, tf, nullptr, a.data());
  TransformImage(img.data(), h, w, tf, nullptr, b.data());
  EXPECT_EQ(a, b);
  double off = (1 - kSide) / 2;
  ExpectNear(a, ReferenceCrop(img, h, w, off, off, kSide, S), 1e-5f);
}

TEST(AugmentTest, NoCropSameSizeIsIdentity) {
  const int n = 12;
  std::vector<uint8_t> img = TestImage(n, n);
  ImageTransform tf;
  tf.out_size = n;
  tf.crop = false;
  std::vector<float> out(3 * n * n);
  TransformImage(img.data(), n, n, tf, nullptr, out.data());
  for (int c = 0; c < 3; ++c) {
    for (int y = 0; y < n; ++y) {
      for (int x = 0; x < n; ++x) {
        ASSERT_FLOAT_EQ(out[(size_t(c) * n + y) * n + x],
                        img[(size_t(y) * n + x) * 3 + c] / 255.0f);
      }
    }
  }
  // jitter off and a random generator: still identity without a crop
  tf.jitter = false;
  core::Rng rng(3);
  std::vector<float> again(out.size());
  TransformImage(img.data(), n, n, tf, &rng, again.data());
  EXPECT_EQ(again, out);
}

TEST(AugmentTest, RandomCropOffsetsComeFromTheRng) {
  const int h = 24, w = 24, S = 10;
  std::vector<uint8_t> img = TestImage(h, w);
  ImageTransform tf;
  tf.out_size = S;
  tf.jitter = false;
  for (uint64_t seed : {1, 2, 3}) {
    core::Rng rng(seed), mirror(seed);
    std::vector<float> out(3 * S * S);
    TransformImage(img.data(), h, w, tf, &rng, out.data());
    double y1 = mirror.Uniform(0.0, 1.0 - kSide);
    double x1 = mirror.Uniform(0.0, 1.0 - kSide);
    ExpectNear(out, ReferenceCrop(img, h, w, y1, x1, kSide, S), 1e-5f);
    EXPECT_EQ(rng.NextU64(), mirror.NextU64()) << "two draws per frame without jitter";
  }
}

TEST(AugmentTest, JitterOnGreyImageIsBrightnessOnly) {
  // grey has zero saturation, so contrast, saturation and hue leave it unchanged
  const int n = 8;
  std::vector<uint8_t> img(n * n * 3, 128);
  ImageTransform tf;
  tf.out_size = n;
  core::Rng rng(11), mirror(11);
  std::vector<float> out(3 * n * n);
  TransformImage(img.data(), n, n, tf, &rng, out.data());
  mirror.Uniform();
  mirror.Uniform();
  float delta = float(mirror.Uniform(-0.2, 0.2));
  for (float v : out) ASSERT_NEAR(v, 128 / 255.0f + delta, 1e-5);
}

TEST(AugmentTest, JitterStaysInRangeAndDependsOnSeed) {
  const int h = 16, w = 16, S = 12;
  std::vector<uint8_t> img = TestImage(h, w);
  ImageTransform tf;
  tf.out_size = S;
  std::vector<float> a(3 * S * S), b(3 * S * S), c(3 * S * S);
  core::Rng r1(5), r2(5), r3(6);
  TransformImage(img.data(), h, w, tf, &r1, a.data());
  TransformImage(img.data(), h, w, tf, &r2, b.data());
  TransformImage(img.data(), h, w, tf, &r3, c.data());
  EXPECT_EQ(a, b);
  EXPECT_NE(a, c);
  for (float v : a) {
    ASSERT_GE(v, 0.0f);
    ASSERT_LE(v, 1.0f);
  }
  std::vector<float> eval(3 * S * S);
  TransformImage(img.data(), h, w, tf, nullptr, eval.data());
  EXPECT_NE(a, eval);
  EXPECT_THROW(TransformImage(img.data(), 0, w, tf, nullptr, eval.data()), core::Error);
}

}  // namespace
}  // namespace muvla::data
