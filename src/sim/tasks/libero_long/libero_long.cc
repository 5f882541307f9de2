#include "sim/tasks/libero_long/libero_long.h"

#include <string>

#include "core/error.h"
#include "sim/tasks/libero_goal/libero_goal.h"

namespace muvla::sim {

namespace {
enum Item { kRedCube = 0, kGreenCube = 1, kYellowCylinder = 2, kPlate = 3, kBowl = 4 };
constexpr int kHorizon = 240;
}  // namespace

std::unique_ptr<Task> MakeLiberoLong(int index, const TaskParams& overrides) {
  struct Entry {
    const char* instruction;
    LiberoGoal first, second;
  };
  static const Entry kTasks[kLiberoSuiteSize] = {
      {"put the red cube in the bowl and put the green cube on the plate", InGoal(kRedCube, kBowl),
       OnGoal(kGreenCube, kPlate)},
      {"put the green cube in the bowl and put the red cube on the plate",
       InGoal(kGreenCube, kBowl), OnGoal(kRedCube, kPlate)},
      {"put the red cube in the bowl and put the yellow cylinder on the plate",
       InGoal(kRedCube, kBowl), OnGoal(kYellowCylinder, kPlate)},
      {"put the green cube on the plate and put the yellow cylinder in the bowl",
       OnGoal(kGreenCube, kPlate), InGoal(kYellowCylinder, kBowl)},
      {"put the red cube on the plate and push the bowl to the left", OnGoal(kRedCube, kPlate),
       PushGoal(kBowl, 0, 1)},
      {"stack the red cube on the green cube and push the plate to the front",
       OnGoal(kRedCube, kGreenCube), PushGoal(kPlate, 1, 0)},
      {"push the plate to the front and put the green cube on it", PushGoal(kPlate, 1, 0),
       OnGoal(kGreenCube, kPlate)},
      {"push the bowl to the left and put the red cube in it", PushGoal(kBowl, 0, 1),
       InGoal(kRedCube, kBowl)},
      {"stack the green cube on the red cube and put the yellow cylinder on the plate",
       OnGoal(kGreenCube, kRedCube), OnGoal(kYellowCylinder, kPlate)},
      {"put the yellow cylinder in the bowl and put the red cube on the plate",
       InGoal(kYellowCylinder, kBowl), OnGoal(kRedCube, kPlate)},
  };
  MUVLA_CHECK(index >= 0 && index < kLiberoSuiteSize, "LiberoLong: no task {}", index);
  LiberoTaskDef def = LiberoGoalScene();
  def.instruction = kTasks[index].instruction;
  def.goals = {kTasks[index].first, kTasks[index].second};
  return MakeLiberoTask("LiberoLong" + std::to_string(index) + "-v0", "LiberoLong", def,
                        kHorizon, overrides);
}

}  // namespace muvla::sim
