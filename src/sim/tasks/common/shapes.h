// Object shapes and colour palettes of the Remember* families (spec §7-§9), built from
// primitive geoms (one MuJoCo body per object; no meshes).
#pragma once

#include <array>
#include <string>
#include <vector>

#include "sim/scene.h"

namespace muvla::sim {

// Spec §8 order: the first N of these make RememberShapeN.
enum class Shape { kCube, kSphere, kCylinder, kCross, kTorus, kStar, kPyramide, kTShape,
                   kCrescent };
constexpr int kNumShapes = 9;

const char* ShapeName(Shape shape);
// Geoms in the object frame (object centre at the origin), scale s = 0.02.
std::vector<GeomSpec> ShapeGeoms(Shape shape);
// Lowest z of the shape's geoms in the object frame (e.g. -0.02 for the cube).
double ShapeLowestZ(Shape shape);

// A flat 5-ring target (ManiSkill build_red_white_target): ring i (0 = outermost) has radius
// radius·(5 - i)/5 and colour `a` for even i, `b` (white) for odd i. Visual-only thin
// cylinders stacked 0.2 mm apart (no z-fighting), the lowest 0.1 mm above the body origin.
// `group` 3 hides the target from the sensor cameras (spec §1.7).
std::vector<GeomSpec> RingTarget(double radius, const std::array<double, 3>& a,
                                 const std::array<double, 3>& b, int group = -1);

struct Colour {
  const char* name;
  std::array<int, 3> rgb;  // 0-255
};

// RememberColor palette (spec §7, 9 entries, "Olive" is really orange as upstream).
const std::vector<Colour>& RememberColorPalette();
// The out-of-distribution palette of the paper's colour-swap probe.
const std::vector<Colour>& OodPalette();
// RememberShapeAndColor colours: Red, Green, Blue.
const std::vector<Colour>& ShapeAndColorPalette();

}  // namespace muvla::sim
