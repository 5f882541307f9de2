#include "sim/tasks/libero_spatial/libero_spatial.h"

#include <string>

#include "core/error.h"
#include "sim/tasks/common/libero_task.h"

namespace muvla::sim {

namespace {
enum Item { kTarget = 0, kOther = 1, kPlate = 2, kBowl = 3, kCylinder = 4, kBlock = 5 };
constexpr int kHorizon = 120;
using XY = std::array<double, 2>;
}  // namespace

std::unique_ptr<Task> MakeLiberoSpatial(int index, const TaskParams& overrides) {
  struct Layout {
    const char* where;  // which blue cube
    XY target, other, plate, bowl, cylinder, block;
    bool on_block;      // the target starts on the block (its xy then ignored)
  };
  // Nominal places (x away from the robot, y to its left), every footprint ≥ 2.6 cm from the
  // next before the ±1 cm jitter; the relation each instruction names holds for every draw;
  // the target within the arm's reach at grasp height (x ≤ ~0.17 m).
  static const Layout kLayouts[kLiberoSuiteSize] = {
      {"between the plate and the bowl", {0.06, 0.0}, {-0.08, 0.09}, {0.06, -0.15},
       {0.06, 0.15}, {-0.07, -0.07}, {0.19, 0.02}, false},
      {"next to the bowl", {0.0, 0.03}, {0.17, -0.03}, {0.08, -0.13}, {0.0, 0.16},
       {0.17, 0.12}, {-0.08, -0.12}, false},
      {"in the middle of the table", {0.05, 0.0}, {-0.08, -0.14}, {0.16, -0.12}, {0.16, 0.13},
       {-0.07, 0.12}, {-0.08, 0.0}, false},
      {"next to the cylinder", {0.12, 0.0}, {-0.06, 0.13}, {-0.02, -0.13}, {0.15, -0.14},
       {0.12, 0.09}, {0.2, 0.18}, false},
      {"on the green block", {0, 0}, {-0.05, -0.03}, {0.12, -0.13}, {-0.05, 0.14}, {0.18, 0.0},
       {0.11, 0.12}, true},
      {"next to the plate", {0.1, 0.035}, {-0.07, 0.16}, {0.1, -0.1}, {0.13, 0.16},
       {-0.04, -0.11}, {-0.07, 0.03}, false},
      {"closest to the robot", {-0.09, 0.0}, {0.14, 0.03}, {0.05, -0.13}, {0.03, 0.15},
       {0.17, -0.06}, {0.2, 0.15}, false},
      {"farthest from the robot", {0.14, -0.02}, {-0.07, 0.04}, {0.04, -0.13}, {0.03, 0.15},
       {-0.07, -0.09}, {0.2, 0.15}, false},
      {"on the left", {0.04, 0.18}, {0.04, -0.17}, {0.1, 0.0}, {-0.07, -0.06}, {-0.07, 0.07},
       {0.2, -0.13}, false},
      {"on the right", {0.04, -0.18}, {0.04, 0.17}, {0.1, 0.0}, {-0.07, 0.06}, {-0.07, -0.07},
       {0.2, 0.13}, false},
  };
  MUVLA_CHECK(index >= 0 && index < kLiberoSuiteSize, "LiberoSpatial: no task {}", index);
  using namespace libero_rgb;
  const Layout& l = kLayouts[index];
  LiberoTaskDef def;
  def.items = {{"blue cube", LiberoKind::kCube, kBlue},
               {"blue cube", LiberoKind::kCube, kBlue},
               {"plate", LiberoKind::kPlate, kWhite},
               {"bowl", LiberoKind::kBowl, kBlack},
               {"yellow cylinder", LiberoKind::kCylinder, kYellow},
               {"green block", LiberoKind::kBlock, kGreen}};
  def.place = {l.target, l.other, l.plate, l.bowl, l.cylinder, l.block};
  if (l.on_block) def.on = {kBlock, -1, -1, -1, -1, -1};
  def.instruction =
      std::string("pick up the blue cube ") + l.where + " and place it on the plate";
  def.goals = {OnGoal(kTarget, kPlate)};
  return MakeLiberoTask("LiberoSpatial" + std::to_string(index) + "-v0", "LiberoSpatial", def,
                        kHorizon, overrides);
}

}  // namespace muvla::sim
