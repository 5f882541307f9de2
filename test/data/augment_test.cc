// Tests for data/augment: the crop-and-resize against a slow double-precision reference, the
// eval path's determinism, random-crop offsets, and jitter's brightness on a grey image.
#include "data/augment.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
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

// MapToCrop against the pixels: on a source whose red channel is 2·column and green 2·row,
// bilinear resampling is exact, so the transformed image's channels say which source
// coordinate each output pixel sampled. A source point mapped by MapToCrop must land where the
// (linear) output ramp reads the point's own source coordinate, for the eval crop, random
// crops (the box TransformImage reports) and the plain resize.
TEST(AugmentTest, MapToCropFollowsTheSamplingGrid) {
  const int h = 90, w = 100, S = 24;
  std::vector<uint8_t> img(size_t(h) * w * 3, 0);
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < w; ++x) {
      img[(size_t(y) * w + x) * 3 + 0] = uint8_t(2 * x);
      img[(size_t(y) * w + x) * 3 + 1] = uint8_t(2 * y);
    }
  double worst = 0;
  for (int trial = 0; trial < 6; ++trial) {
    ImageTransform tf;
    tf.out_size = S;
    tf.jitter = false;
    tf.crop = trial != 5;
    core::Rng rng{uint64_t(trial)}, mirror{uint64_t(trial)};
    std::vector<float> out(3 * S * S), plain(3 * S * S);
    CropBox box;
    TransformImage(img.data(), h, w, tf, trial < 2 ? nullptr : &rng, out.data(), &box);
    TransformImage(img.data(), h, w, tf, trial < 2 ? nullptr : &mirror, plain.data());
    EXPECT_EQ(out, plain) << "reporting the box changes nothing";
    // the output ramp: source column (row) read by output column (row) j, linear in j
    auto source_x = [&](double j) {
      const double a = out[0 * S * S + 0] * 255.0 / 2.0, b = out[0 * S * S + S - 1] * 255.0 / 2.0;
      return a + (b - a) * j / (S - 1);
    };
    auto source_y = [&](double i) {
      const double a = out[1 * S * S + 0] * 255.0 / 2.0, b = out[1 * S * S + (S - 1) * S] * 255.0 / 2.0;
      return a + (b - a) * i / (S - 1);
    };
    for (double u : {-0.6, -0.1, 0.33, 0.7}) {
      for (double v : {-0.5, 0.05, 0.8}) {
        double cu = 0, cv = 0;
        MapToCrop(box, h, w, S, u, v, &cu, &cv);
        const double j = (cu + 1) / 2 * S - 0.5, i = (cv + 1) / 2 * S - 0.5;
        const double ex = (u + 1) / 2 * w - 0.5, ey = (v + 1) / 2 * h - 0.5;
        const double err = std::max(std::abs(source_x(j) - ex), std::abs(source_y(i) - ey));
        worst = std::max(worst, err);
        EXPECT_LT(err, 0.02) << "trial " << trial << " (u, v) = (" << u << ", " << v << ")";
      }
    }
  }
  std::printf("MapToCrop: worst error %.5f source pixels\n", worst);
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
