#include "sim/tasks/libero_object/libero_object.h"

#include <string>

#include "core/error.h"
#include "sim/tasks/common/libero_task.h"

namespace muvla::sim {

namespace {
constexpr int kHorizon = 120;
constexpr int kBowl = 10;
}  // namespace

std::unique_ptr<Task> MakeLiberoObject(int index, const TaskParams& overrides) {
  MUVLA_CHECK(index >= 0 && index < kLiberoSuiteSize, "LiberoObject: no task {}", index);
  using namespace libero_rgb;
  const std::pair<const char*, std::array<double, 3>> colours[5] = {
      {"red", kRed}, {"green", kGreen}, {"blue", kBlue}, {"yellow", kYellow}, {"purple", kPurple}};
  LiberoTaskDef def;
  for (const LiberoKind kind : {LiberoKind::kCube, LiberoKind::kCylinder}) {
    for (const auto& [name, rgb] : colours) {
      def.items.push_back({std::string(name) + (kind == LiberoKind::kCube ? " cube" : " cylinder"),
                           kind, rgb});
      def.place.push_back({kDrawnPlace, kDrawnPlace});
    }
  }
  def.items.push_back({"bowl", LiberoKind::kBowl, kBlack});
  def.place.push_back({0.12, -0.13});
  def.slots = {{-0.06, -0.06}, {-0.06, 0.08}, {0.05, 0.01}, {0.06, 0.15}, {0.15, 0.06}};
  def.instruction = "pick up the " + def.items[size_t(index)].name + " and place it in the bowl";
  def.goals = {InGoal(index, kBowl)};
  return MakeLiberoTask("LiberoObject" + std::to_string(index) + "-v0", "LiberoObject", def,
                        kHorizon, overrides);
}

}  // namespace muvla::sim
