// Contact sheets: one image showing what a policy saw during an episode, frame by frame.
//
// Each tile is one observation o_t: the cameras side by side (in observation order) under a
// label strip with "t <step> <PHASE>" drawn in a built-in 3×5 pixel font and a phase colour
// bar (cue = yellow, empty = grey, act = green, other = blue). Tiles fill rows left to right.
#pragma once

#include <vector>

#include "core/image.h"
#include "core/observation.h"

namespace muvla::eval {

struct ContactSheetOptions {
  int columns = 4;      // tiles per row
  int downscale = 1;    // 1 = native camera resolution, 2 = half (box filter), ...
};

// Builds the sheet from observations o_0 … o_T (all with the same cameras and image size).
// Throws Error on an empty list or mismatched cameras.
core::Image BuildContactSheet(const std::vector<core::Observation>& frames,
                              const ContactSheetOptions& options = {});

// Draws `text` (digits, A-Z with lower case drawn as upper case, space and the punctuation
// . , - + : = / ( ) % _ #) at (x, y) with pixel `scale`, colour `rgb`, 4 × scale pixels per
// character; pixels outside the image are clipped. Unknown characters are drawn as a box.
void DrawText(core::Image* image, int x, int y, const std::string& text, int scale,
              const uint8_t rgb[3]);

}  // namespace muvla::eval
