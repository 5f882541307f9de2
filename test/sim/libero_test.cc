// The LIBERO-style suites (docs/TASKS.md, "LIBERO-style suites"): the goal predicates on both
// sides of each threshold; the layouts (no overlaps, the spatial relation each Spatial
// instruction names, the Object suite's draw); one scene for every Goal and Long task, so that
// only the instruction tells them apart; every item in view throughout; the expert's success
// only once it has let go; zero actions never succeed; bad definitions rejected. (The registry
// sweep covers loading, determinism, shapes, tracks and the expert's success rate.)
#include <algorithm>
#include <cmath>
#include <set>

#include "core/error.h"
#include "sim/tasks/common/libero_task.h"
#include "sim_fixture.h"

namespace muvla::sim {
namespace {

using testing::LiberoTaskNames;
using testing::StrictMujocoTest;
using testing::TestName;
using Vec3 = std::array<double, 3>;

LiberoPose At(Vec3 pos, Vec3 start = {0, 0, 0}, std::array<double, 4> quat = {1, 0, 0, 0}) {
  LiberoPose p;
  p.pos = pos;
  p.start = start;
  p.quat = quat;
  return p;
}

TEST(LiberoGoalHolds, OnAPlateWithinReachResting) {
  const LiberoGoal g = OnGoal(0, 1);
  const LiberoPose plate = At({0.1, 0.2, 0.01});  // top at z 0.02
  auto holds = [&](Vec3 cube, bool held = false) {
    return LiberoGoalHolds(g, LiberoKind::kCube, LiberoKind::kPlate, At(cube), plate, held);
  };
  EXPECT_TRUE(holds({0.1, 0.2, 0.04}));                 // resting on its top
  EXPECT_TRUE(holds({0.1 + 0.054, 0.2, 0.04}));         // reach 5.5 cm
  EXPECT_FALSE(holds({0.1 + 0.056, 0.2, 0.04}));
  EXPECT_FALSE(holds({0.1, 0.2 - 0.056, 0.04}));
  EXPECT_TRUE(holds({0.1, 0.2, 0.04 + 0.009}));          // gap up to 1 cm
  EXPECT_FALSE(holds({0.1, 0.2, 0.04 + 0.011}));         // still above it
  EXPECT_TRUE(holds({0.1, 0.2, 0.04 - 0.007}));          // pressed in up to 8 mm
  EXPECT_FALSE(holds({0.1, 0.2, 0.02}));                 // sunk to the table
  EXPECT_FALSE(holds({0.1, 0.2, 0.04}, /*held=*/true));  // not yet let go
}

TEST(LiberoGoalHolds, OnACubeAndOnABlock) {
  const LiberoGoal g = OnGoal(0, 1);
  const LiberoPose cube = At({0, 0, 0.02});  // top at 0.04
  EXPECT_TRUE(LiberoGoalHolds(g, LiberoKind::kCube, LiberoKind::kCube, At({0.014, 0, 0.06}),
                              cube, false));
  EXPECT_FALSE(LiberoGoalHolds(g, LiberoKind::kCube, LiberoKind::kCube, At({0.016, 0, 0.06}),
                               cube, false));
  const LiberoPose block = At({0, 0, 0.015});  // top at 0.03
  EXPECT_TRUE(LiberoGoalHolds(g, LiberoKind::kCylinder, LiberoKind::kBlock,
                              At({0, 0.034, 0.06}), block, false));
  EXPECT_FALSE(LiberoGoalHolds(g, LiberoKind::kCylinder, LiberoKind::kBlock,
                               At({0, 0.036, 0.06}), block, false));
  EXPECT_FALSE(LiberoGoalHolds(g, LiberoKind::kCylinder, LiberoKind::kBlock,
                               At({0, 0, 0.03}), block, false));  // beside it, on the table
}

TEST(LiberoGoalHolds, InABowlNearItsAxisAndDown) {
  const LiberoGoal g = InGoal(0, 1);
  const LiberoPose bowl = At({0.05, 0.1, 0.0});  // floor top at 0.006
  auto holds = [&](Vec3 cube, bool held = false) {
    return LiberoGoalHolds(g, LiberoKind::kCube, LiberoKind::kBowl, At(cube), bowl, held);
  };
  EXPECT_TRUE(holds({0.05, 0.1, 0.026}));
  EXPECT_TRUE(holds({0.05 + 0.044, 0.1, 0.026}));
  EXPECT_FALSE(holds({0.05 + 0.046, 0.1, 0.026}));
  EXPECT_TRUE(holds({0.05, 0.1, 0.026 + 0.019}));   // bottom within 2 cm of the floor
  EXPECT_FALSE(holds({0.05, 0.1, 0.026 + 0.021}));  // above the rim, being carried
  EXPECT_FALSE(holds({0.05, 0.1, 0.026}, /*held=*/true));
}

TEST(LiberoGoalHolds, PushedFarEnoughAlongItsDirectionUpright) {
  const Vec3 start{0.05, -0.1, 0.01};
  const LiberoGoal front = PushGoal(0, 1, 0, 0.08), left = PushGoal(0, 0, 1, 0.08);
  auto holds = [&](const LiberoGoal& g, Vec3 now, std::array<double, 4> q = {1, 0, 0, 0}) {
    return LiberoGoalHolds(g, LiberoKind::kPlate, LiberoKind::kCube, At(now, start, q), {},
                           /*held=*/true);  // a push ignores the pads
  };
  EXPECT_TRUE(holds(front, {0.05 + 0.081, -0.1 + 0.03, 0.01}));
  EXPECT_FALSE(holds(front, {0.05 + 0.079, -0.1, 0.01}));
  EXPECT_FALSE(holds(front, {0.05 - 0.1, -0.1, 0.01}));           // the other way
  EXPECT_FALSE(holds(left, {0.05 + 0.1, -0.1, 0.01}));            // along x, not y
  EXPECT_TRUE(holds(left, {0.05, -0.1 + 0.081, 0.01}));
  const double tilt = 30 * M_PI / 180;                            // up = cos 30° < 0.9
  EXPECT_FALSE(holds(front, {0.05 + 0.1, -0.1, 0.01}, {std::cos(tilt / 2), std::sin(tilt / 2), 0, 0}));
  const double small = 20 * M_PI / 180;                           // cos 20° > 0.9
  EXPECT_TRUE(holds(front, {0.05 + 0.1, -0.1, 0.01}, {std::cos(small / 2), std::sin(small / 2), 0, 0}));
}

// The items each episode shows, by the task's episode_info ("item<k>_shown").
std::vector<int> Shown(const Task& task) {
  std::vector<int> shown;
  const auto info = task.episode_info();
  for (int k = 0;; ++k) {
    const auto it = info.find("item" + std::to_string(k) + "_shown");
    if (it == info.end()) break;
    if (it->second != 0) shown.push_back(k);
  }
  return shown;
}

class LiberoSweep : public StrictMujocoTest, public ::testing::WithParamInterface<std::string> {};

// Nothing stands in anything else at the start (circles around the footprints, ≥ 5 mm apart,
// items that start on another item aside), and every item shown is in view.
TEST_P(LiberoSweep, LayoutsKeepTheItemsApartAndInView) {
  auto task = MakeTask(GetParam(), {{"render", 0}});
  const LiberoTaskDef* def = LiberoDefinition(*task);
  ASSERT_NE(def, nullptr);
  double worst = 1;
  std::string where;
  for (uint64_t seed = 0; seed < 30; ++seed) {
    task->Reset(4242424242ULL + seed);
    const auto places = task->ObjectPlaces();
    const std::vector<int> shown = Shown(*task);
    ASSERT_EQ(places.size(), def->items.size());
    for (size_t k = 0; k < places.size(); ++k) {
      const bool is_shown = std::count(shown.begin(), shown.end(), int(k)) > 0;
      EXPECT_EQ(places[k].visible, is_shown) << "seed " << seed << " item " << k;
    }
    for (size_t i = 0; i < shown.size(); ++i) {
      for (size_t j = i + 1; j < shown.size(); ++j) {
        const int a = shown[i], b = shown[j];
        const bool stacked = !def->on.empty() && (def->on[size_t(a)] == b || def->on[size_t(b)] == a);
        if (stacked) continue;
        const auto& p = places[size_t(a)].pos;
        const auto& q = places[size_t(b)].pos;
        const double gap = std::hypot(p[0] - q[0], p[1] - q[1]) -
                           LiberoFootprint(def->items[size_t(a)].kind) -
                           LiberoFootprint(def->items[size_t(b)].kind);
        if (gap < worst) {
          worst = gap;
          where = "seed " + std::to_string(seed) + ": " + def->items[size_t(a)].name + " and " +
                  def->items[size_t(b)].name;
        }
      }
    }
  }
  EXPECT_GE(worst, 0.005) << "closest pair: " << where << ", gap " << worst << " m";
}

TEST_P(LiberoSweep, ZeroActionsNeverSucceed) {
  auto task = MakeTask(GetParam(), {{"render", 0}});
  for (uint64_t seed : {11u, 12u}) {
    task->Reset(seed);
    float best = 0;
    while (!task->done()) best = std::max(best, task->Step(core::Action{}).reward);
    EXPECT_FALSE(task->success_once()) << "seed " << seed;
    EXPECT_LT(best, 1.0f) << "seed " << seed;
  }
  ExpectNoDataWarnings(*task);
}

// The expert's episodes: every item stays in view (nothing is hidden: the first goal's result
// of a Long task too); success comes only once the fingers have let the carried item go.
TEST_P(LiberoSweep, ExpertSucceedsOnlyOnceItLetGoAndEverythingStaysInView) {
  auto task = MakeTask(GetParam(), {{"render", 0}});
  const LiberoTaskDef* def = LiberoDefinition(*task);
  ASSERT_NE(def, nullptr);
  const bool last_carries = def->goals.back().type != LiberoGoal::Type::kPush;
  for (uint64_t seed : {21u, 22u, 23u}) {
    task->Reset(seed);
    const std::vector<int> shown = Shown(*task);
    while (!task->done()) {
      const StepResult r = task->Step(task->ExpertAction());
      const auto places = task->ObjectPlaces();
      for (int k : shown) {
        ASSERT_TRUE(places[size_t(k)].visible) << "seed " << seed << " t " << task->elapsed_steps();
      }
      if (r.success && last_carries) {
        // proprio[6]: the finger opening, ≈ 0.034 m while a 4 cm item is squeezed
        EXPECT_GT(r.observation.proprio[6], 0.038) << "seed " << seed;
      }
    }
    EXPECT_TRUE(task->success_once()) << "seed " << seed;
  }
}

INSTANTIATE_TEST_SUITE_P(AllLibero, LiberoSweep, ::testing::ValuesIn(LiberoTaskNames()),
                         [](const auto& info) { return TestName(info.param); });

// The Goal and Long suites: the same scene (pixels and arm) for the same seed in all twenty
// tasks; only the instruction differs. Every instruction of the four suites is its own.
TEST(LiberoSuites, GoalAndLongTasksShowOneSceneAndDifferOnlyInTheirInstruction) {
  std::set<std::string> instructions;
  for (const std::string& name : LiberoTaskNames()) {
    instructions.insert(MakeTask(name, {{"render", 0}})->instruction());
  }
  EXPECT_EQ(instructions.size(), 40u);
  for (uint64_t seed : {4242424242ULL, 7ULL}) {
    auto first = MakeTask("LiberoGoal0-v0");
    const core::Observation o0 = first->Reset(seed);
    for (const char* suite : {"LiberoGoal", "LiberoLong"}) {
      for (int i = 0; i < 10; ++i) {
        const std::string name = suite + std::to_string(i) + "-v0";
        const core::Observation o = MakeTask(name)->Reset(seed);
        EXPECT_EQ(o.cameras, o0.cameras) << name << " seed " << seed;
        EXPECT_EQ(o.proprio, o0.proprio) << name << " seed " << seed;
      }
    }
  }
}

// The Spatial suite: the relation each instruction names holds between the target (item 0)
// and the other blue cube (item 1) in every draw, checked here from the places alone.
TEST(LiberoSuites, SpatialInstructionsNameTheTargetByARelationThatHolds) {
  enum Item { kTarget, kOther, kPlate, kBowl, kCylinder, kBlock };
  auto dist = [](const Vec3& a, const Vec3& b) { return std::hypot(a[0] - b[0], a[1] - b[1]); };
  // distance from p to the segment a-b (xy)
  auto to_segment = [](const Vec3& p, const Vec3& a, const Vec3& b) {
    const double vx = b[0] - a[0], vy = b[1] - a[1];
    const double t = std::clamp(((p[0] - a[0]) * vx + (p[1] - a[1]) * vy) / (vx * vx + vy * vy), 0.0, 1.0);
    return std::hypot(p[0] - a[0] - t * vx, p[1] - a[1] - t * vy);
  };
  for (int i = 0; i < 10; ++i) {
    const std::string name = "LiberoSpatial" + std::to_string(i) + "-v0";
    auto task = MakeTask(name, {{"render", 0}});
    const std::string text = task->instruction();
    for (uint64_t seed = 0; seed < 30; ++seed) {
      task->Reset(1000 + seed);
      const auto pl = task->ObjectPlaces();
      auto P = [&](int k) { return pl[size_t(k)].pos; };
      const Vec3 t = P(kTarget), o = P(kOther);
      bool ok = false;
      if (text.find("between the plate and the bowl") != std::string::npos) {
        ok = to_segment(t, P(kPlate), P(kBowl)) < 0.02 && to_segment(o, P(kPlate), P(kBowl)) > 0.08;
      } else if (text.find("next to the bowl") != std::string::npos) {
        ok = dist(t, P(kBowl)) < 0.7 * dist(o, P(kBowl));
      } else if (text.find("next to the cylinder") != std::string::npos) {
        ok = dist(t, P(kCylinder)) < 0.7 * dist(o, P(kCylinder));
      } else if (text.find("next to the plate") != std::string::npos) {
        ok = dist(t, P(kPlate)) < 0.7 * dist(o, P(kPlate));
      } else if (text.find("on the green block") != std::string::npos) {
        ok = t[2] > o[2] + 0.02 && dist(t, P(kBlock)) < 0.01;
      } else if (text.find("in the middle of the table") != std::string::npos) {
        // nearer the middle of everything on the table than the other one
        Vec3 c{0, 0, 0};
        for (const auto& p : pl) c = {c[0] + p.pos[0] / pl.size(), c[1] + p.pos[1] / pl.size(), 0};
        ok = dist(t, c) < 0.6 * dist(o, c);
      } else if (text.find("closest to the robot") != std::string::npos) {
        ok = t[0] < o[0] - 0.1;
      } else if (text.find("farthest from the robot") != std::string::npos) {
        ok = t[0] > o[0] + 0.1;
      } else if (text.find("on the left") != std::string::npos) {
        ok = t[1] > o[1] + 0.2;
      } else if (text.find("on the right") != std::string::npos) {
        ok = t[1] < o[1] - 0.2;
      } else {
        FAIL() << name << ": no check for '" << text << "'";
      }
      EXPECT_TRUE(ok) << name << " seed " << seed << ": '" << text << "' target (" << t[0] << ", "
                      << t[1] << ") other (" << o[0] << ", " << o[1] << ")";
    }
  }
}

// The Object suite: the task's object and four others, each of the nine others seen over the
// seeds, no place used twice.
TEST(LiberoSuites, ObjectTasksShowTheirObjectAndFourDrawnOthers) {
  auto task = MakeTask("LiberoObject3-v0", {{"render", 0}});
  const LiberoTaskDef* def = LiberoDefinition(*task);
  ASSERT_NE(def, nullptr);
  EXPECT_EQ(task->instruction(), "pick up the " + def->items[3].name + " and place it in the bowl");
  std::set<int> seen;
  for (uint64_t seed = 0; seed < 60; ++seed) {
    task->Reset(seed);
    const std::vector<int> shown = Shown(*task);
    ASSERT_EQ(shown.size(), 6u) << "seed " << seed;  // five objects and the bowl
    EXPECT_TRUE(std::count(shown.begin(), shown.end(), 3)) << "seed " << seed;
    EXPECT_TRUE(std::count(shown.begin(), shown.end(), 10)) << "seed " << seed;
    seen.insert(shown.begin(), shown.end());
  }
  EXPECT_EQ(seen.size(), 11u) << "every object appears in some episode";
}

TEST(LiberoSuites, BadDefinitionsAreRejectedWithTheirReason) {
  LiberoTaskDef def;
  def.instruction = "put the cube on the plate";
  def.items = {{"cube", LiberoKind::kCube, {1, 0, 0}}, {"plate", LiberoKind::kPlate, {1, 1, 1}}};
  def.place = {{0, 0}, {0.1, 0.1}};
  def.goals = {OnGoal(0, 1)};
  EXPECT_NO_THROW(MakeLiberoTask("Good-v0", "Test", def, 50, {{"render", 0}}));
  auto expect_error = [](LiberoTaskDef d, const std::string& part) {
    try {
      MakeLiberoTask("Bad-v0", "Test", d, 50, {{"render", 0}});
      ADD_FAILURE() << "expected an Error containing '" << part << "'";
    } catch (const core::Error& e) {
      EXPECT_NE(std::string(e.what()).find(part), std::string::npos) << e.what();
      EXPECT_NE(std::string(e.what()).find("Bad-v0"), std::string::npos) << e.what();
    }
  };
  LiberoTaskDef d = def;
  d.goals = {OnGoal(1, 0)};
  expect_error(d, "cannot be grasped");
  d = def;
  d.goals = {InGoal(0, 1)};
  expect_error(d, "not a bowl");
  d = def;
  d.goals = {PushGoal(1, 0.6, 0.8)};
  expect_error(d, "an axis direction");
  d = def;
  d.goals = {OnGoal(0, 5)};
  expect_error(d, "onto item 5");
  d = def;
  d.place.pop_back();
  expect_error(d, "1 places for 2 items");
  d = def;
  d.goals.clear();
  expect_error(d, "no goals");
  d = def;
  d.on = {1, 0};
  expect_error(d, "cannot start on item");
  d = def;
  d.place = {{kDrawnPlace, kDrawnPlace}, {kDrawnPlace, kDrawnPlace}};
  d.slots = {{0, 0}};
  expect_error(d, "2 drawn goal items for 1 slots");
}

}  // namespace
}  // namespace muvla::sim
