#include "sim/tasks/remember_shape_and_color/remember_shape_and_color.h"

#include <cmath>

#include "core/error.h"
#include "sim/tasks/common/cue_recall.h"

namespace muvla::sim {

std::unique_ptr<Task> MakeRememberShapeAndColorTask(int num_colours, int num_shapes,
                                                    const TaskParams& overrides) {
  CueRecallVariant v;
  // Upstream ids: 3x2 (6 objects), 3x3 (9), 5x3 (15): "<shapes or colours>x<...>" as upstream.
  const int total = num_colours * num_shapes;
  const std::string id = total == 15 ? "5x3" : (total == 9 ? "3x3" : "3x2");
  v.name = "RememberShapeAndColor" + id + "-VLA-v0";
  v.family = "RememberShapeAndColor";
  v.instruction =
      "Observe the object's shape and color, wait, then touch the object of the same shape and "
      "color.";
  MUVLA_CHECK(!overrides.count("num_candidates"),
              "{}: the object set is fixed; choose another variant instead of num_candidates",
              v.name);
  MUVLA_CHECK(!overrides.count("ood_colours"),
              "{}: has no ood_colours parameter (RememberColor's; use palette = 1)", v.name);
  int palette = 0;
  if (overrides.count("palette")) palette = int(std::lround(overrides.at("palette")));
  MUVLA_CHECK(palette == 0 || palette == 1, "{}: palette must be 0 or 1, got {}", v.name, palette);
  const std::vector<Colour>& colours = palette == 0 ? ShapeAndColorPalette() : OodPalette();
  const Shape shapes[5] = {Shape::kCube, Shape::kSphere, Shape::kTShape, Shape::kCross,
                           Shape::kTorus};
  // shape-major enumeration over 5 shapes × 3 colours, truncated to `total`
  for (int s = 0; s < 5 && int(v.objects.size()) < total; ++s) {
    for (int c = 0; c < 3 && int(v.objects.size()) < total; ++c) {
      v.objects.push_back({shapes[s], colours[c]});
    }
  }
  v.layout = CueRecallLayout::kArcPaired;
  v.smoothness_penalty = false;
  return std::make_unique<CueRecallTask>(v, overrides);
}

}  // namespace muvla::sim
