#include "sim/tasks/remember_color/remember_color.h"

#include <algorithm>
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
  int palette = 0, ood = 0;
  if (overrides.count("num_candidates")) n = int(std::lround(overrides.at("num_candidates")));
  if (overrides.count("palette")) palette = int(std::lround(overrides.at("palette")));
  if (overrides.count("ood_colours")) ood = int(std::lround(overrides.at("ood_colours")));
  MUVLA_CHECK(palette == 0 || palette == 1, "{}: palette must be 0 (standard) or 1 (OOD), got {}",
              v.name, palette);
  const std::vector<Colour>& colours = palette == 0 ? RememberColorPalette() : OodPalette();
  MUVLA_CHECK(2 <= n && n <= int(colours.size()),
              "{}: num_candidates {} out of range 2..{} for palette {}", v.name, n,
              colours.size(), palette);
  // ood_colours = k: candidates 0 … k−1 take the OOD palette's first k colours (the paper's
  // colour-swap probe), the others keep theirs
  MUVLA_CHECK(ood >= 0 && ood <= std::min(n, int(OodPalette().size())) && (ood == 0 || palette == 0),
              "{}: ood_colours {} out of range 0..{} (with palette 0)", v.name, ood,
              std::min(n, int(OodPalette().size())));
  for (int k = 0; k < n; ++k)
    v.objects.push_back({Shape::kCube, k < ood ? OodPalette()[size_t(k)] : colours[size_t(k)]});
  v.layout = n == 3 ? CueRecallLayout::kLineSpread : CueRecallLayout::kArc;
  v.smoothness_penalty = true;
  auto task = std::make_unique<CueRecallTask>(v, overrides);
  return task;
}

}  // namespace muvla::sim
