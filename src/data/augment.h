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

// Writes 3×out_size×out_size floats to `out`. `rng` == nullptr selects the evaluation path.
void TransformImage(const uint8_t* hwc, int height, int width, const ImageTransform& transform,
                    core::Rng* rng, float* out);

}  // namespace muvla::data
