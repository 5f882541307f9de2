#include "sim/tasks/libero_goal/libero_goal.h"

#include <string>

#include "core/error.h"

namespace muvla::sim {

namespace {
enum Item { kRedCube = 0, kGreenCube = 1, kYellowCylinder = 2, kPlate = 3, kBowl = 4 };
constexpr int kHorizon = 120;
}  // namespace

LiberoTaskDef LiberoGoalScene() {
  using namespace libero_rgb;
  LiberoTaskDef def;
  def.items = {{"red cube", LiberoKind::kCube, kRed},
               {"green cube", LiberoKind::kCube, kGreen},
               {"yellow cylinder", LiberoKind::kCylinder, kYellow},
               {"plate", LiberoKind::kPlate, kWhite},
               {"bowl", LiberoKind::kBowl, kBlack}};
  // within the arm's reach at grasp height (x ≤ ~0.17 m) also after the ±1 cm jitter, and the
  // plate's place still reachable once pushed 9.5 cm to the front
  def.place = {{-0.05, -0.03}, {-0.04, 0.07}, {0.14, 0.0}, {0.04, -0.15}, {0.07, 0.14}};
  return def;
}

std::unique_ptr<Task> MakeLiberoGoal(int index, const TaskParams& overrides) {
  struct Entry {
    const char* instruction;
    LiberoGoal goal;
  };
  static const Entry kTasks[kLiberoSuiteSize] = {
      {"put the red cube in the bowl", InGoal(kRedCube, kBowl)},
      {"put the red cube on the plate", OnGoal(kRedCube, kPlate)},
      {"put the green cube in the bowl", InGoal(kGreenCube, kBowl)},
      {"put the green cube on the plate", OnGoal(kGreenCube, kPlate)},
      {"put the yellow cylinder on the plate", OnGoal(kYellowCylinder, kPlate)},
      {"put the yellow cylinder in the bowl", InGoal(kYellowCylinder, kBowl)},
      {"stack the red cube on the green cube", OnGoal(kRedCube, kGreenCube)},
      {"stack the green cube on the red cube", OnGoal(kGreenCube, kRedCube)},
      {"push the plate to the front", PushGoal(kPlate, 1, 0)},
      {"push the bowl to the left", PushGoal(kBowl, 0, 1)},
  };
  MUVLA_CHECK(index >= 0 && index < kLiberoSuiteSize, "LiberoGoal: no task {}", index);
  LiberoTaskDef def = LiberoGoalScene();
  def.instruction = kTasks[index].instruction;
  def.goals = {kTasks[index].goal};
  return MakeLiberoTask("LiberoGoal" + std::to_string(index) + "-v0", "LiberoGoal", def,
                        kHorizon, overrides);
}

}  // namespace muvla::sim
