#include "sim/tasks/remember_color/remember_color.h"

#include <cmath>

#include "core/error.h"
#include "sim/tasks/common/cue_recall.h"

namespace muvla::sim {

std::unique_ptr<Task> MakeRememberColorTask(int num_candidates, const TaskParams& overrides) {
  CueRecallVariant v;
  v.name = "RememberColor" + std::to_string(num_candidates) + "-VLA-v0";
  v.family = "RememberColor";
  v.instruction = "Observe the cube's color, wait, then touch the cube of the same color.";
  int n = num_candidates;
  int palette = 0;
  if (overrides.count("num_candidates")) n = int(std::lround(overrides.at("num_candidates")));
  if (overrides.count("palette")) palette = int(std::lround(overrides.at("palette")));
  MUVLA_CHECK(palette == 0 || palette == 1, "{}: palette must be 0 (standard) or 1 (OOD), got {}",
              v.name, palette);
  const std::vector<Colour>& colours = palette == 0 ? RememberColorPalette() : OodPalette();
  MUVLA_CHECK(2 <= n && n <= int(colours.size()),
              "{}: num_candidates {} out of range 2..{} for palette {}", v.name, n,
              colours.size(), palette);
  for (int k = 0; k < n; ++k) v.objects.push_back({Shape::kCube, colours[k]});
  v.layout = n == 3 ? CueRecallLayout::kLineSpread : CueRecallLayout::kArc;
  v.smoothness_penalty = true;
  auto task = std::make_unique<CueRecallTask>(v, overrides);
  return task;
}

}  // namespace muvla::sim
