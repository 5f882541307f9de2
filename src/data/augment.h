// Image pipeline from stored uint8 frames to model input (float, channel-first, [0, 1]).
// Training (OFT): random resized crop of 90% area (side sqrt(0.9), aspect 1, random offset),
// bilinear resize to out_size, then brightness (±0.2), contrast [0.8, 1.2], saturation
// [0.8, 1.2], hue (±0.05), in that order, each drawn per frame. Evaluation: the centre crop of
// side sqrt(0.9) resized to out_size. With augment disabled at training, the centre crop too
// (train and test then see the same pixels).
#pragma once

#include "core/image.h"
#include "core/rng.h"

namespace muvla::data {

struct ImageTransform {
  int out_size = 64;
  bool crop = true;    // false: plain resize of the whole frame
  bool jitter = true;  // colour jitter (training only)
};

// The source window a transform sampled: top-left corner and side, as fractions of the source
// height and width (the whole frame is {0, 0, 1}).
struct CropBox {
  double y1 = 0, x1 = 0, side = 1;
};

// Writes 3×out_size×out_size floats to `out`. `rng` == nullptr selects the evaluation path.
// With `box`, also reports the window it sampled (the same draws either way).
void TransformImage(const uint8_t* hwc, int height, int width, const ImageTransform& transform,
                    core::Rng* rng, float* out, CropBox* box = nullptr);

// A point (u, v) in [-1, 1]² of the source frame (u right, v down, pixel i's centre at
// (i + 0.5) / n · 2 − 1) mapped to the same convention in the transformed out_size image, with
// the crop's exact bilinear sampling grid.
void MapToCrop(const CropBox& box, int height, int width, int out_size, double u, double v,
               double* out_u, double* out_v);

}  // namespace muvla::data
