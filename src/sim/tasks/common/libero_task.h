// The LIBERO-style suites (docs/TASKS.md, "LIBERO-style suites"): fully observable tabletop
// tasks, each one plain-English instruction, modelled on the structure of LIBERO's four suites
// (Spatial, Object, Goal, Long) with our Panda, cameras, controller and primitive objects.
// Nothing is hidden and nothing must be remembered: the success of every task is a function of
// what the base camera shows now.
//
// A task is data (LiberoTaskDef): its items, where they stand, and the goals that must hold at
// once. One engine (libero_task.cc) draws the layout, checks the goals and scripts the
// privileged expert, which does the goals in order:
//   - kOn / kIn: pick the item (jaw across it, along world y), lift, carry it over the
//     destination, lower it to rest on (in) it, open, rise;
//   - kPush: the closed gripper as a paddle (its face normal along the push), from behind the
//     item, re-centred whenever the item drifts off the line.
// Goals (all at once, on the same step; the episode ends on success):
//   - kOn(a, s): a's centre within the support's reach in xy (plate 5.5 cm, block 3.5 cm,
//     cube 1.5 cm), a's bottom within [-8, +10] mm of s's top, and a not grasped;
//   - kIn(a, bowl): a's centre within 4.5 cm of the bowl's axis, a's bottom within 2 cm of the
//     bowl's floor, a not grasped;
//   - kPush(a, dir, d): a moved at least d along dir from where the episode put it, upright.
// Layout: every placed item at its nominal xy plus U(±1 cm) per axis (an item that starts on
// another: that one's xy plus U(±0.5 cm)); cubes also yawed by U(±0.1 rad); stream 1 of the
// episode seed. Items with drawn places (the Object suite) go to
// `slots` in a random order: the goals' items always, the rest drawn from the others; the
// items not drawn stay parked out of view.
//
// Frames: x points away from the robot (its base at x = -0.615), y to the robot's left; the
// instructions say "front" for +x, "back" for -x, "left" for +y, "right" for -y.
#pragma once

#include <array>
#include <limits>
#include <memory>
#include <string>
#include <vector>

#include "sim/task.h"

namespace muvla::sim {

enum class LiberoKind {
  kCube,      // edge 4 cm
  kCylinder,  // radius 2 cm, height 6 cm
  kPlate,     // radius 7 cm, height 2 cm
  kBowl,      // outer radius 6.5 cm, walls 4.2 cm high
  kBlock,     // 9 × 9 × 3 cm, a low stand
};

struct LiberoItem {
  std::string name;  // as the instructions say it: "red cube"
  LiberoKind kind = LiberoKind::kCube;
  std::array<double, 3> rgb{1, 1, 1};
};

struct LiberoGoal {
  enum class Type { kOn, kIn, kPush };
  Type type = Type::kOn;
  int item = 0;                           // the item moved
  int onto = -1;                          // kOn / kIn: where it goes
  std::array<double, 2> direction{0, 0};  // kPush: unit world-xy direction
  double distance = 0.08;                 // kPush: m
};

constexpr double kDrawnPlace = std::numeric_limits<double>::quiet_NaN();

struct LiberoTaskDef {
  std::string instruction;
  std::vector<LiberoItem> items;
  // Nominal xy of each item (world, m); {kDrawnPlace, kDrawnPlace} = drawn into `slots`.
  std::vector<std::array<double, 2>> place;
  std::vector<std::array<double, 2>> slots;  // places of the drawn items (Object suite)
  // Where each item starts: -1 on the table, k on item k (a placed support on the table; the
  // nominal xy is then ignored). Empty = all on the table.
  std::vector<int> on;
  std::vector<LiberoGoal> goals;
};

// A task of a suite: registry id `name` ("LiberoGoal3-v0"), family ("LiberoGoal"), its
// definition and default horizon. Checks the definition (indices, kinds, directions) and throws
// Error naming what is wrong.
std::unique_ptr<Task> MakeLiberoTask(std::string name, std::string family,
                                     const LiberoTaskDef& def, int horizon,
                                     const TaskParams& overrides);

// The suites' registry entries: task I of a suite whose factory is Make(index, overrides).
using LiberoSuiteFactory = std::unique_ptr<Task> (*)(int index, const TaskParams& overrides);
template <LiberoSuiteFactory Make, int I>
std::unique_ptr<Task> MakeLiberoSuiteTask(const TaskParams& overrides) {
  return Make(I, overrides);
}
constexpr int kLiberoSuiteSize = 10;  // tasks per suite

// The definition a Libero* task was made from; nullptr for any other task.
const LiberoTaskDef* LiberoDefinition(const Task& task);
// Radius (m) of a circle around the item's footprint (to a corner for cubes and blocks).
double LiberoFootprint(LiberoKind kind);

// Where an item is now (world, m; unit quaternion w, x, y, z) and where the episode put it.
struct LiberoPose {
  std::array<double, 3> pos{0, 0, 0};
  std::array<double, 4> quat{1, 0, 0, 0};
  std::array<double, 3> start{0, 0, 0};
};
// Whether goal `g` holds (the rules above); `onto` is ignored by kPush, `held` (both pads on
// the item) by kPush only.
bool LiberoGoalHolds(const LiberoGoal& g, LiberoKind item_kind, LiberoKind onto_kind,
                     const LiberoPose& item, const LiberoPose& onto, bool held);

// Shorthands for the suites' definitions.
LiberoGoal OnGoal(int item, int onto);
LiberoGoal InGoal(int item, int bowl);
LiberoGoal PushGoal(int item, double dx, double dy, double distance = 0.08);
// The suites' colours (0..1).
namespace libero_rgb {
constexpr std::array<double, 3> kRed{0.85, 0.1, 0.1}, kGreen{0.1, 0.7, 0.15},
    kBlue{0.1, 0.25, 0.9}, kYellow{0.95, 0.85, 0.1}, kOrange{1.0, 0.5, 0.0},
    kPurple{0.55, 0.15, 0.75}, kWhite{0.93, 0.93, 0.93}, kBlack{0.12, 0.12, 0.13};
}  // namespace libero_rgb

}  // namespace muvla::sim
