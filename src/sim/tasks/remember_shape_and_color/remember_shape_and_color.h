// RememberShapeAndColor{3x2, 3x3, 5x3}-VLA-v0 (spec §9): remember shape and colour together.
// Objects = shape-major enumeration of {cube, sphere, t_shape, cross, torus} × {Red, Green,
// Blue}, truncated to 6 / 9 / 15 ("3x2" = 3 colours × 2 shapes). Arc layout of spec §9.
//
// Family parameters: palette (0 = Red/Green/Blue, default; 1 = the first 3 OOD colours).
#pragma once

#include <memory>

#include "sim/task.h"

namespace muvla::sim {

std::unique_ptr<Task> MakeRememberShapeAndColorTask(int num_colours, int num_shapes,
                                                    const TaskParams& overrides);

template <int C, int S>
std::unique_ptr<Task> MakeRememberShapeAndColor(const TaskParams& overrides) {
  return MakeRememberShapeAndColorTask(C, S, overrides);
}

}  // namespace muvla::sim
