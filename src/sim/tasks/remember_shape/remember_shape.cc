#include "sim/tasks/remember_shape/remember_shape.h"

#include <cmath>

#include "core/error.h"
#include "sim/tasks/common/cue_recall.h"

namespace muvla::sim {

std::unique_ptr<Task> MakeRememberShapeTask(int num_candidates, const TaskParams& overrides) {
  CueRecallVariant v;
  v.name = "RememberShape" + std::to_string(num_candidates) + "-VLA-v0";
  v.family = "RememberShape";
  v.instruction = "Observe the object's shape, wait, then touch the object of the same shape.";
  int n = num_candidates;
  if (overrides.count("num_candidates")) n = int(std::lround(overrides.at("num_candidates")));
  MUVLA_CHECK(!overrides.count("palette") && !overrides.count("ood_colours"),
              "{}: has no palette or ood_colours parameter (all objects blue)", v.name);
  MUVLA_CHECK(2 <= n && n <= kNumShapes, "{}: num_candidates {} out of range 2..{}", v.name, n,
              kNumShapes);
  const Colour blue{"Blue", {0, 0, 255}};
  for (int k = 0; k < n; ++k) v.objects.push_back({Shape(k), blue});
  v.layout = n == 3 ? CueRecallLayout::kLineSpread : CueRecallLayout::kArc;
  v.smoothness_penalty = true;
  return std::make_unique<CueRecallTask>(v, overrides);
}

}  // namespace muvla::sim
