// Image pipeline: crop-and-resize with tf.image.crop_and_resize's bilinear sampling (the op
// OFT/dlimp use for both the random 90%-area crop and the evaluation centre crop), then colour
// jitter in dlimp's order (brightness, contrast, saturation, hue), clipping to [0, 1] after
// each op (saturation and hue share one HSV round trip). Plain loops over a channel-first
// float buffer; no allocation.
#include "data/augment.h"

#include <algorithm>
#include <cmath>
#include <vector>

#include "core/error.h"

namespace muvla::data {

namespace {

constexpr double kCropSide = 0.9486832980505138;  // sqrt(0.9): crop side as a fraction of H, W

// tf.image.crop_and_resize for one box [y1, x1, y2, x2] in normalised coordinates. The source
// is H×W×3 uint8, the output 3×S×S floats in [0, 1].
void CropAndResize(const uint8_t* hwc, int height, int width, double y1, double x1, double y2,
                   double x2, int S, float* out) {
  const size_t plane = size_t(S) * S;
  for (int i = 0; i < S; ++i) {
    double in_y = S > 1 ? y1 * (height - 1) + i * (y2 - y1) * (height - 1) / double(S - 1)
                        : 0.5 * (y1 + y2) * (height - 1);
    in_y = std::clamp(in_y, 0.0, double(height - 1));
    int top = int(std::floor(in_y));
    int bottom = std::min(int(std::ceil(in_y)), height - 1);
    float y_lerp = float(in_y - top);
    for (int j = 0; j < S; ++j) {
      double in_x = S > 1 ? x1 * (width - 1) + j * (x2 - x1) * (width - 1) / double(S - 1)
                          : 0.5 * (x1 + x2) * (width - 1);
      in_x = std::clamp(in_x, 0.0, double(width - 1));
      int left = int(std::floor(in_x));
      int right = std::min(int(std::ceil(in_x)), width - 1);
      float x_lerp = float(in_x - left);
      const uint8_t* tl = hwc + (size_t(top) * width + left) * 3;
      const uint8_t* tr = hwc + (size_t(top) * width + right) * 3;
      const uint8_t* bl = hwc + (size_t(bottom) * width + left) * 3;
      const uint8_t* br = hwc + (size_t(bottom) * width + right) * 3;
      for (int c = 0; c < 3; ++c) {
        float top_v = tl[c] + (float(tr[c]) - tl[c]) * x_lerp;
        float bottom_v = bl[c] + (float(br[c]) - bl[c]) * x_lerp;
        out[c * plane + size_t(i) * S + j] = (top_v + (bottom_v - top_v) * y_lerp) / 255.0f;
      }
    }
  }
}

inline float Clip01(float v) { return std::min(1.0f, std::max(0.0f, v)); }

// RGB in [0, 1] -> HSV with h in [0, 1) (TensorFlow's convention).
inline void RgbToHsv(float r, float g, float b, float* h, float* s, float* v) {
  float mx = std::max(r, std::max(g, b));
  float mn = std::min(r, std::min(g, b));
  float range = mx - mn;
  *v = mx;
  *s = mx > 0.0f ? range / mx : 0.0f;
  if (range <= 0.0f) {
    *h = 0.0f;
    return;
  }
  float hh;
  if (mx == r) {
    hh = (g - b) / range;
  } else if (mx == g) {
    hh = 2.0f + (b - r) / range;
  } else {
    hh = 4.0f + (r - g) / range;
  }
  hh /= 6.0f;
  if (hh < 0.0f) hh += 1.0f;
  *h = hh;
}

inline void HsvToRgb(float h, float s, float v, float* r, float* g, float* b) {
  float hh = (h - std::floor(h)) * 6.0f;
  int sector = std::min(int(hh), 5);
  float f = hh - float(sector);
  float p = v * (1.0f - s);
  float q = v * (1.0f - s * f);
  float t = v * (1.0f - s * (1.0f - f));
  switch (sector) {
    case 0:
      *r = v;
      *g = t;
      *b = p;
      break;
    case 1:
      *r = q;
      *g = v;
      *b = p;
      break;
    case 2:
      *r = p;
      *g = v;
      *b = t;
      break;
    case 3:
      *r = p;
      *g = q;
      *b = v;
      break;
    case 4:
      *r = t;
      *g = p;
      *b = v;
      break;
    default:
      *r = v;
      *g = p;
      *b = q;
      break;
  }
}

// Scales saturation by `sat_factor` and shifts hue by `hue_delta`, per pixel, then clips.
void AdjustHsv(float* chw, size_t plane, float sat_factor, float hue_delta) {
  float* R = chw;
  float* G = chw + plane;
  float* B = chw + 2 * plane;
  for (size_t p = 0; p < plane; ++p) {
    float h, s, v;
    RgbToHsv(R[p], G[p], B[p], &h, &s, &v);
    s = Clip01(s * sat_factor);
    h = h + hue_delta;
    h -= std::floor(h);
    HsvToRgb(h, s, v, &R[p], &G[p], &B[p]);
    R[p] = Clip01(R[p]);
    G[p] = Clip01(G[p]);
    B[p] = Clip01(B[p]);
  }
}

}  // namespace

void MapToCrop(const CropBox& box, int height, int width, int out_size, double u, double v,
               double* out_u, double* out_v) {
  // source pixel index -> output index: the inverse of CropAndResize's sampling grid
  auto map = [&](double c, double start, int n) {
    const double src = (c + 1.0) / 2.0 * n - 0.5;
    const double step = out_size > 1 ? box.side * (n - 1) / double(out_size - 1) : 1.0;
    const double j = n > 1 ? (src - start * (n - 1)) / step : (out_size - 1) / 2.0;
    return (j + 0.5) / out_size * 2.0 - 1.0;
  };
  *out_u = map(u, box.x1, width);
  *out_v = map(v, box.y1, height);
}

void TransformImage(const uint8_t* hwc, int height, int width, const ImageTransform& transform,
                    core::Rng* rng, float* out, CropBox* box) {
  MUVLA_CHECK(height > 0 && width > 0, "TransformImage: empty source image {}x{}", height, width);
  MUVLA_CHECK(transform.out_size > 0, "TransformImage: out_size {} must be positive",
              transform.out_size);
  const int S = transform.out_size;
  const size_t plane = size_t(S) * S;

  // crop box: random offset for training, centred for evaluation, whole frame without crop
  double y1 = 0.0, x1 = 0.0, side = 1.0;
  if (transform.crop) {
    side = kCropSide;
    if (rng != nullptr) {
      y1 = rng->Uniform(0.0, 1.0 - side);
      x1 = rng->Uniform(0.0, 1.0 - side);
    } else {
      y1 = x1 = (1.0 - side) / 2.0;
    }
  }
  CropAndResize(hwc, height, width, y1, x1, y1 + side, x1 + side, S, out);
  if (box != nullptr) *box = {y1, x1, side};
  if (rng == nullptr || !transform.jitter) return;

  // colour jitter, each factor drawn per frame, in dlimp's order
  const float brightness = float(rng->Uniform(-0.2, 0.2));
  const float contrast = float(rng->Uniform(0.8, 1.2));
  const float saturation = float(rng->Uniform(0.8, 1.2));
  const float hue = float(rng->Uniform(-0.05, 0.05));

  for (size_t i = 0; i < 3 * plane; ++i) out[i] = Clip01(out[i] + brightness);
  for (int c = 0; c < 3; ++c) {
    float* ch = out + c * plane;
    double sum = 0.0;
    for (size_t i = 0; i < plane; ++i) sum += ch[i];
    float mean = float(sum / double(plane));
    for (size_t i = 0; i < plane; ++i) ch[i] = Clip01((ch[i] - mean) * contrast + mean);
  }
  AdjustHsv(out, plane, saturation, hue);
}

}  // namespace muvla::data
