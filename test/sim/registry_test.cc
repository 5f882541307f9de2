// Registry sweep (STYLE practice 2): every MuJoCo task (Remember* and the spatial-memory
// families of spec §2-§6) loads without MuJoCo warnings, resets deterministically, declares and
// delivers the observation/action shapes of spec §1.3/§1.5 and the horizon/termination of the
// §0.1 table, follows the phase timing and action freezing of §1.6, and its scripted expert
// solves a small seed set; plus the bad-input contract (unknown task, unknown parameter, NaN,
// step after the end) for one task of every family.
#include <cmath>
#include <set>

#include "core/error.h"
#include "core/rng.h"
#include "sim/task_util.h"
#include "sim_fixture.h"

namespace muvla::sim {
namespace {

using testing::MujocoTaskNames;
using testing::RememberTaskNames;
using testing::StrictMujocoTest;
using testing::TabletopTaskNames;
using testing::TestName;

// Spec §0.1: VLA horizon and whether success terminates, per family.
struct FamilyContract {
  int horizon;
  bool terminates;
  const char* first_phase;
};
FamilyContract ContractOf(const TaskSpec& spec) {
  const std::string& f = spec.family;
  if (f == "ShellGame") return {30, true, "cue"};
  if (f == "Intercept" || f == "InterceptGrab") return {60, false, "act"};
  if (f == "Rotate") {
    return {spec.name.find("Strict") != std::string::npos ? 90 : 60, false, "act"};
  }
  if (f == "TakeItBack") return {60, false, "push"};
  if (f == "LiberoLong") return {240, true, "act"};
  if (f.rfind("Libero", 0) == 0) return {120, true, "act"};
  return {25, false, "cue"};  // Remember*
}

// Experts below the 90 % bar on 100 seeds (docs/RESULTS.md, "Expert success on all 23 tasks"):
// excluded from ExpertSolvesSmallSeedSet only, each with its measured rate (`expert_probe TASK
// 100`, seeds 4242424242 + i). Everything else in the sweep still runs for them. None at present.
const std::set<std::string>& ExpertsBelowTheBar() {
  static const std::set<std::string> kBelow = {};
  return kBelow;
}

class RegistrySweep : public StrictMujocoTest, public ::testing::WithParamInterface<std::string> {};

TEST_P(RegistrySweep, LoadsResetsDeterministicallyWithDeclaredShapes) {
  auto task = MakeTask(GetParam());
  const TaskSpec& spec = task->spec();
  const FamilyContract contract = ContractOf(spec);
  EXPECT_EQ(spec.name, GetParam());
  EXPECT_EQ(spec.horizon, contract.horizon);
  EXPECT_EQ(spec.success_terminates, contract.terminates);
  EXPECT_FALSE(spec.instruction.empty());
  const core::Observation a = task->Reset(4242424242ULL);
  const auto info_a = task->episode_info();
  const core::Observation b = task->Reset(4242424242ULL);
  EXPECT_EQ(task->episode_info(), info_a);
  ASSERT_EQ(a.cameras.size(), 2u);
  EXPECT_EQ(a.cameras[0].first, "base");
  EXPECT_EQ(a.cameras[1].first, "wrist");
  for (const auto& [name, img] : a.cameras) {
    EXPECT_EQ(img.height, 128) << name;
    EXPECT_EQ(img.width, 128) << name;
    EXPECT_EQ(img.channels, 3) << name;
    EXPECT_EQ(img.pixels.size(), size_t(128 * 128 * 3)) << name;
  }
  EXPECT_EQ(a.cameras, b.cameras) << "same seed must give identical pixels";
  EXPECT_EQ(a.proprio, b.proprio);
  EXPECT_EQ(a.step, 0);
  EXPECT_EQ(a.phase, contract.first_phase);
  EXPECT_EQ(a.instruction, task->instruction());
  EXPECT_FALSE(a.instruction.empty());
  // TCP near (-0.07, 0, 0.32), pointing down, fingers open (spec §1.2)
  EXPECT_NEAR(a.proprio[0], -0.07, 0.03);
  EXPECT_NEAR(a.proprio[1], 0.0, 0.03);
  EXPECT_NEAR(a.proprio[2], 0.32, 0.03);
  EXPECT_NEAR(std::abs(a.proprio[3]), M_PI, 0.1);
  EXPECT_NEAR(a.proprio[6], 0.08, 1e-6);
  // a different seed gives a different episode (arm noise and the scene draw)
  const core::Observation c = task->Reset(8);
  EXPECT_NE(c.proprio, a.proprio);
  EXPECT_NE(c.cameras, a.cameras);
  ExpectNoDataWarnings(*task);
}

// Same seed and same (random, clipped) actions -> bit-identical trajectories, and no MuJoCo
// warning under arbitrary actions.
TEST_P(RegistrySweep, RandomActionEpisodesAreDeterministic) {
  auto task = MakeTask(GetParam(), {{"render", 0}});
  std::vector<core::Proprio> first, second;
  for (auto* out : {&first, &second}) {
    task->Reset(5);
    core::Rng rng(77);
    while (!task->done()) {
      core::Action act{};
      for (float& v : act) v = float(rng.Uniform(-1.5, 1.5));
      out->push_back(task->Step(act).observation.proprio);
    }
  }
  EXPECT_EQ(first, second);
  ExpectNoDataWarnings(*task);
}

// Task::ObjectPlaces over an expert episode: a fixed number of tracked objects (at least one),
// slot k at scene body k's place (TabletopTask::ObjectPos; the cue-recall candidates against
// their recorded places once revealed), and a parked body never visible.
TEST_P(RegistrySweep, ObjectTracksFollowTheBodies) {
  auto task = MakeTask(GetParam(), {{"render", 0}});
  auto* tt = dynamic_cast<TabletopTask*>(task.get());
  task->Reset(7);
  const size_t n = task->ObjectPlaces().size();
  ASSERT_GE(n, 1u) << "a MuJoCo task tracks its objects";
  int visible = 0;
  while (!task->done()) {
    const std::vector<ObjectPlace> places = task->ObjectPlaces();
    ASSERT_EQ(places.size(), n) << "t " << task->elapsed_steps();
    const auto info = task->episode_info();
    for (size_t k = 0; k < n; ++k) {
      const std::string where = "t " + std::to_string(task->elapsed_steps()) + " object " +
                                std::to_string(k);
      if (places[k].pos[2] > 100) {
        EXPECT_FALSE(places[k].visible) << where << ": parked";
      }
      visible += places[k].visible;
      if (tt) {
        EXPECT_EQ(places[k].pos, tt->ObjectPos(int(k))) << where;
      } else if (places[k].visible && task->phase() == "act") {
        const std::string p = "object" + std::to_string(k) + "_";
        // free bodies: revealed at the recorded place, then under physics (contacts settle them)
        EXPECT_NEAR(places[k].pos[0], info.at(p + "x"), 0.02) << where;
        EXPECT_NEAR(places[k].pos[1], info.at(p + "y"), 0.02) << where;
      }
    }
    task->Step(task->ExpertAction());
  }
  EXPECT_GT(visible, 0) << "no object was ever visible";
}

INSTANTIATE_TEST_SUITE_P(AllTasks, RegistrySweep, ::testing::ValuesIn(MujocoTaskNames()),
                         [](const auto& info) { return TestName(info.param); });

class RememberPhases : public StrictMujocoTest,
                       public ::testing::WithParamInterface<std::string> {};

TEST_P(RememberPhases, PhaseTimingAndActionFreezing) {
  auto task = MakeTask(GetParam(), {{"render", 0}});
  for (uint64_t seed : {1u, 2u, 3u}) {
    core::Observation obs = task->Reset(seed);
    const auto info = task->episode_info();
    const int c = int(info.at("cue_steps")), e = int(info.at("empty_steps"));
    ASSERT_GE(c, 1);
    ASSERT_LE(c, 5);
    ASSERT_GE(e, 1);
    ASSERT_LE(e, 5);
    const core::Proprio start = obs.proprio;
    core::Action full{1, -1, 1, 1, 1, 1, 1};
    for (int t = 0; t < c + e; ++t) {
      EXPECT_EQ(task->phase(), t < c ? "cue" : "empty") << "t=" << t;
      const StepResult r = task->Step(full);  // frozen: replaced by zeros
      EXPECT_FALSE(r.success);
      for (int i = 0; i < 3; ++i) EXPECT_NEAR(r.observation.proprio[i], start[i], 2e-3) << "t=" << t;
    }
    EXPECT_EQ(task->phase(), "act");
    const core::Proprio frozen_end = task->Step(full).observation.proprio;  // now it moves
    EXPECT_GT(frozen_end[0] - start[0], 0.005) << "free actions must move the arm";
    int steps = task->elapsed_steps();
    while (!task->done()) {
      const StepResult r = task->Step({});
      ++steps;
      EXPECT_EQ(r.truncated, steps == 25);
      EXPECT_FALSE(r.terminated);
    }
    EXPECT_EQ(task->elapsed_steps(), 25);
  }
  ExpectNoDataWarnings(*task);
}

// The privileged goal in episode_info is where the expert ends: the target's place, visible
// from the reveal (goal_from = C + E).
TEST_P(RememberPhases, GoalIsWhereTheExpertSucceeds) {
  auto task = MakeTask(GetParam(), {{"render", 0}});
  for (uint64_t seed : {4u, 5u}) {
    core::Observation obs = task->Reset(seed);
    const auto info = task->episode_info();
    ASSERT_TRUE(info.count("goal_x") && info.count("goal_y") && info.count("goal_z"));
    EXPECT_EQ(info.at("goal_from"), info.at("cue_steps") + info.at("empty_steps"));
    // every candidate's place is recorded by identity; the target's is the goal
    const int n = int(info.at("num_candidates")), target = int(info.at("target"));
    EXPECT_EQ(info.count("object" + std::to_string(n) + "_x"), 0u);
    for (int k = 0; k < n; ++k) {
      const std::string p = "object" + std::to_string(k) + "_";
      ASSERT_TRUE(info.count(p + "x") && info.count(p + "y") && info.count(p + "z")) << p;
      for (int j = 0; j < k; ++j) {
        const std::string q = "object" + std::to_string(j) + "_";
        EXPECT_GT(std::hypot(info.at(p + "x") - info.at(q + "x"), info.at(p + "y") - info.at(q + "y")),
                  0.03) << "objects " << j << " and " << k << " share a place, seed " << seed;
      }
    }
    const std::string tp = "object" + std::to_string(target) + "_";
    EXPECT_EQ(info.at(tp + "x"), info.at("goal_x"));
    EXPECT_EQ(info.at(tp + "y"), info.at("goal_y"));
    bool success = false;
    while (!task->done() && !success) {
      const StepResult r = task->Step(task->ExpertAction());
      success = r.success;
      obs = r.observation;
    }
    ASSERT_TRUE(success) << "seed " << seed;
    EXPECT_NEAR(obs.proprio[0], info.at("goal_x"), 0.03) << "seed " << seed;
    EXPECT_NEAR(obs.proprio[1], info.at("goal_y"), 0.03) << "seed " << seed;
    EXPECT_EQ(task->episode_info(), info) << "the goal is fixed per episode";
  }
}

// The expert settles expert_hover above the target centre (the funnel has closed: it is within
// 1 cm of the recorded place horizontally), for the default and an explicit height; heights that would touch the
// objects or leave the success sphere are refused.
TEST_P(RememberPhases, ExpertSettlesAtExpertHover) {
  for (double hover : {0.0, 0.02, 0.04}) {  // 0: the default
    TaskParams params = {{"render", 0}};
    if (hover > 0) params["expert_hover"] = hover;
    auto task = MakeTask(GetParam(), params);
    const double want = hover > 0 ? hover : 0.02;
    EXPECT_EQ(task->spec().params.at("expert_hover"), want);
    core::Observation obs = task->Reset(8);
    const auto info = task->episode_info();
    EXPECT_EQ(info.at("expert_hover"), want) << "recorded with every episode (and demonstration)";
    while (!task->done()) obs = task->Step(task->ExpertAction()).observation;
    EXPECT_NEAR(std::hypot(obs.proprio[0] - info.at("goal_x"), obs.proprio[1] - info.at("goal_y")),
                0.0, 0.01) << "hover " << want;
    // some shapes settle below their recorded place, so the height is measured from the live
    // centre: the closest approach, reached at the end
    EXPECT_NEAR(task->episode_outcome().at("target_min_distance"), want, 0.006) << "hover " << want;
  }
  for (double bad : {0.005, 0.05}) {
    try {
      MakeTask(GetParam(), {{"render", 0}, {"expert_hover", bad}});
      ADD_FAILURE() << "expert_hover " << bad << " accepted";
    } catch (const core::Error& e) {
      EXPECT_NE(std::string(e.what()).find("expert_hover"), std::string::npos) << e.what();
    }
  }
}

// The outcome names the candidate the arm went to. The counterfactual episode has the same
// layout and another target, so driving it with the first episode's expert actions goes to
// the wrong candidate: chosen_correct is 0 there, and 1 in the first.
TEST_P(RememberPhases, OutcomeSaysWhetherTheArmWentToTheTarget) {
  auto task = MakeTask(GetParam(), {{"render", 0}});
  auto other = MakeTask(GetParam(), {{"render", 0}});
  for (uint64_t seed : {6u, 7u}) {
    task->Reset(seed);
    const int target = int(task->episode_info().at("target"));
    other->ResetCounterfactual(seed, target + 1);
    ASSERT_NE(int(other->episode_info().at("target")), target);
    EXPECT_TRUE(task->episode_outcome().empty()) << "no outcome before the act phase";
    while (!task->done()) {
      const core::Action a = task->ExpertAction();
      task->Step(a);
      other->Step(a);
    }
    const auto right = task->episode_outcome(), wrong = other->episode_outcome();
    ASSERT_EQ(right.size(), 3u);
    EXPECT_EQ(right.at("chosen_correct"), 1.0) << "seed " << seed;
    EXPECT_LE(right.at("target_min_distance"), 0.05) << "seed " << seed;
    EXPECT_EQ(right.at("chosen_min_distance"), right.at("target_min_distance"));
    EXPECT_EQ(wrong.at("chosen_correct"), 0.0) << "seed " << seed;
    EXPECT_LE(wrong.at("chosen_min_distance"), 0.05) << "seed " << seed;
    EXPECT_GT(wrong.at("target_min_distance"), 0.05) << "seed " << seed;
  }
}

// name_target = 1 (the fully observable control of the cue-recall tasks): the instruction names
// the episode's target by colour and shape, in every observation of the episode; the default
// instruction never changes with the target.
TEST_P(RememberPhases, NameTargetPutsTheAnswerInTheInstruction) {
  auto named = MakeTask(GetParam(), {{"render", 0}, {"name_target", 1}});
  auto plain = MakeTask(GetParam(), {{"render", 0}});
  const int n = int(named->spec().params.count("num_candidates")
                        ? named->spec().params.at("num_candidates") : 0);
  std::set<std::string> seen;
  for (int cue = 0; cue < std::max(n, 3); ++cue) {
    const core::Observation o = named->ResetCounterfactual(7, cue);
    const core::Observation p = plain->ResetCounterfactual(7, cue);
    EXPECT_EQ(p.instruction, plain->spec().instruction);
    EXPECT_EQ(o.instruction, named->instruction());
    EXPECT_NE(o.instruction, p.instruction) << o.instruction;
    EXPECT_EQ(o.instruction.rfind('.'), o.instruction.size() - 1) << o.instruction;
    const core::Observation later = named->Step(core::Action{}).observation;
    EXPECT_EQ(later.instruction, o.instruction) << "the instruction must hold for the episode";
    seen.insert(o.instruction);
  }
  EXPECT_GE(seen.size(), 2u) << "different targets must be named differently";
  EXPECT_THROW(MakeTask(GetParam(), {{"render", 0}, {"name_target", 2}}), core::Error);
}

// The cue-recall tracks: the target alone during the cue (the object shown), nothing in the
// empty phase (nothing of the answer is supervised there), every candidate from the reveal on.
TEST_P(RememberPhases, ObjectTracksShowTheCueThenEveryCandidate) {
  auto task = MakeTask(GetParam(), {{"render", 0}});
  for (uint64_t seed : {2u, 9u}) {
    task->Reset(seed);
    const auto info = task->episode_info();
    const int n = int(info.at("num_candidates")), target = int(info.at("target"));
    while (!task->done()) {
      const std::vector<ObjectPlace> places = task->ObjectPlaces();
      ASSERT_EQ(int(places.size()), n);
      const std::string phase = task->phase();
      for (int k = 0; k < n; ++k) {
        const bool want = phase == "act" || (phase == "cue" && k == target);
        EXPECT_EQ(places[size_t(k)].visible, want)
            << "seed " << seed << " t " << task->elapsed_steps() << " (" << phase << ") object "
            << k << ", target " << target;
      }
      task->Step(task->ExpertAction());
    }
  }
}

INSTANTIATE_TEST_SUITE_P(Remember, RememberPhases, ::testing::ValuesIn(RememberTaskNames()),
                         [](const auto& info) { return TestName(info.param); });

// ShellGame (spec §2, §1.6): C ~ U{1..5} cue steps with the mugs hidden and actions frozen,
// then "act" with the three mugs revealed and free actions; success terminates.
class ShellGamePhases : public StrictMujocoTest,
                        public ::testing::WithParamInterface<std::string> {};

TEST_P(ShellGamePhases, CueFreezesActionsThenMugsAppear) {
  auto task = MakeTask(GetParam(), {{"render", 0}});
  auto* tt = dynamic_cast<TabletopTask*>(task.get());
  ASSERT_NE(tt, nullptr);
  std::set<int> cues;
  for (uint64_t seed = 1; seed <= 12; ++seed) {
    const core::Observation obs = task->Reset(seed);
    const int c = int(task->episode_info().at("cue_steps"));
    cues.insert(c);
    ASSERT_GE(c, 1);
    ASSERT_LE(c, 5);
    for (int k = 0; k < 3; ++k) EXPECT_GT(tt->ObjectPos(k)[2], 100.0) << "mug visible in cue";
    const core::Proprio start = obs.proprio;
    const core::Action full{1, -1, 1, 1, 1, 1, 1};
    for (int t = 0; t < c; ++t) {
      EXPECT_EQ(task->phase(), "cue") << "t=" << t;
      const StepResult r = task->Step(full);
      EXPECT_FALSE(r.success);
      for (int i = 0; i < 3; ++i) EXPECT_NEAR(r.observation.proprio[i], start[i], 2e-3) << "t=" << t;
    }
    EXPECT_EQ(task->phase(), "act");
    for (int k = 0; k < 3; ++k) EXPECT_LT(tt->ObjectPos(k)[2], 0.2) << "mug " << k << " not revealed";
    const core::Proprio moved = task->Step(full).observation.proprio;
    EXPECT_GT(moved[0] - start[0], 0.005) << "free actions must move the arm";
  }
  EXPECT_GE(cues.size(), 3u) << "cue length is not sampled";
  ExpectNoDataWarnings(*task);
}

// The ShellGame tracks: the ball in view during the cue (the mugs parked), hidden under its mug
// from the reveal until a pick lifts the mug off it; the mugs from the reveal on; the goal
// marker (hidden group 3) never.
TEST_P(ShellGamePhases, ObjectTracksHideTheBallUnderItsCup) {
  auto task = MakeTask(GetParam(), {{"render", 0}});
  bool released = false;
  for (uint64_t seed : {3u, 4u, 5u}) {
    task->Reset(seed);
    const int target = int(task->episode_info().at("target"));
    double rest_z = -1;  // the target mug's height at the reveal
    bool lifted = false;  // more than the 5 cm the ball follows its cup
    while (!task->done()) {
      const std::vector<ObjectPlace> p = task->ObjectPlaces();
      ASSERT_EQ(p.size(), 5u);
      const bool cue = task->phase() == "cue";
      const std::string where = "seed " + std::to_string(seed) + " t " +
                                std::to_string(task->elapsed_steps());
      for (int k = 0; k < 3; ++k) EXPECT_EQ(p[size_t(k)].visible, !cue) << where << " mug " << k;
      EXPECT_FALSE(p[4].visible) << where << ": the goal marker is not rendered";
      if (!cue && rest_z < 0) rest_z = p[size_t(target)].pos[2];
      lifted = lifted || (rest_z >= 0 && p[size_t(target)].pos[2] - rest_z > 0.051);
      if (!lifted) {
        EXPECT_EQ(p[3].visible, cue) << where << ": the ball";
      }
      if (lifted && p[size_t(target)].pos[2] - rest_z > 0.055) {
        EXPECT_TRUE(p[3].visible) << where << ": the mug is lifted off the ball";
        released = true;
      }
      const StepResult r = task->Step(task->ExpertAction());
      if (r.terminated) break;
    }
  }
  if (GetParam() != "ShellGamePick-VLA-v0") {
    EXPECT_FALSE(released) << "only a pick lifts a mug";
  }
}

INSTANTIATE_TEST_SUITE_P(ShellGame, ShellGamePhases,
                         ::testing::Values("ShellGameTouch-VLA-v0", "ShellGamePush-VLA-v0",
                                           "ShellGamePick-VLA-v0"),
                         [](const auto& info) { return TestName(info.param); });

class ExpertSweep : public StrictMujocoTest, public ::testing::WithParamInterface<std::string> {};

TEST_P(ExpertSweep, ExpertSolvesSmallSeedSet) {
  if (ExpertsBelowTheBar().count(GetParam())) GTEST_SKIP() << "expert below the bar (docs/RESULTS.md)";
  auto task = MakeTask(GetParam(), {{"render", 0}});
  const int kSeeds = 10;
  int successes = 0;
  for (int s = 0; s < kSeeds; ++s) {
    task->Reset(1000 + s);
    while (!task->done()) {
      const core::Action a = task->ExpertAction();
      for (float v : a) ASSERT_LE(std::abs(v), 1.0f);
      task->Step(a);
    }
    successes += task->success_once() ? 1 : 0;
  }
  // Remember*: 95 % (spec §10 #6); spatial tasks: the 90 % bar of issue #4 on 100 seeds leaves
  // room for two misses in ten
  const bool remember = task->spec().family.rfind("Remember", 0) == 0;
  EXPECT_GE(successes, remember ? kSeeds * 95 / 100 : kSeeds - 2) << GetParam();
  ExpectNoDataWarnings(*task);
}

TEST_P(ExpertSweep, ExpertIsDeterministic) {
  auto task = MakeTask(GetParam(), {{"render", 0}});
  std::vector<core::Action> first, second;
  for (auto* out : {&first, &second}) {
    task->Reset(99);
    while (!task->done()) {
      out->push_back(task->ExpertAction());
      task->Step(out->back());
    }
  }
  EXPECT_EQ(first, second);
}

INSTANTIATE_TEST_SUITE_P(AllTasks, ExpertSweep, ::testing::ValuesIn(MujocoTaskNames()),
                         [](const auto& info) { return TestName(info.param); });

TEST(RegistryTest, HasTheTwentyThreeMikasaTasksAndTheFortyLiberoTasksInOrder) {
  const std::vector<std::string> remember = {
      "RememberColor3-VLA-v0",          "RememberColor5-VLA-v0",
      "RememberColor9-VLA-v0",          "RememberShape3-VLA-v0",
      "RememberShape5-VLA-v0",          "RememberShape9-VLA-v0",
      "RememberShapeAndColor3x2-VLA-v0", "RememberShapeAndColor3x3-VLA-v0",
      "RememberShapeAndColor5x3-VLA-v0"};
  const std::vector<std::string> spatial = {
      "ShellGameTouch-VLA-v0",      "ShellGamePush-VLA-v0",       "ShellGamePick-VLA-v0",
      "InterceptSlow-VLA-v0",       "InterceptMedium-VLA-v0",     "InterceptFast-VLA-v0",
      "InterceptGrabSlow-VLA-v0",   "InterceptGrabMedium-VLA-v0", "InterceptGrabFast-VLA-v0",
      "RotateLenientPos-VLA-v0",    "RotateLenientPosNeg-VLA-v0", "RotateStrictPos-VLA-v0",
      "RotateStrictPosNeg-VLA-v0",  "TakeItBack-VLA-v0"};
  std::vector<std::string> libero;
  for (const char* suite : {"Spatial", "Object", "Goal", "Long"}) {
    for (int i = 0; i < 10; ++i) libero.push_back("Libero" + std::string(suite) + std::to_string(i) + "-v0");
  }
  EXPECT_EQ(RememberTaskNames(), remember);
  EXPECT_EQ(TabletopTaskNames(), spatial);
  EXPECT_EQ(testing::LiberoTaskNames(), libero);
  EXPECT_EQ(MujocoTaskNames().size(), 23u + 40u);
  for (const std::string& name : spatial) {
    auto task = MakeTask(name, {{"render", 0}});
    EXPECT_NE(dynamic_cast<TabletopTask*>(task.get()), nullptr) << name;
    EXPECT_EQ(FindTask(name).family, task->spec().family) << name;
  }
}

TEST(RegistryTest, LookupIsCaseInsensitiveAndUnknownListsValidNames) {
  EXPECT_EQ(FindTask("remembercolor3-vla-v0").name, "RememberColor3-VLA-v0");
  try {
    FindTask("RememberColour3-VLA-v0");
    FAIL() << "expected Error";
  } catch (const core::Error& e) {
    const std::string what = e.what();
    EXPECT_NE(what.find("unknown task 'RememberColour3-VLA-v0'"), std::string::npos) << what;
    EXPECT_NE(what.find("RememberShapeAndColor5x3-VLA-v0"), std::string::npos) << what;
  }
}

TEST(BadInputTest, UnknownOrBadParametersAreErrors) {
  EXPECT_THROW(MakeTask("RememberColor3-VLA-v0", {{"cue_stepz", 3}}), core::Error);
  EXPECT_THROW(MakeTask("RememberColor3-VLA-v0", {{"num_candidates", 10}}), core::Error);
  EXPECT_THROW(MakeTask("RememberColor9-VLA-v0", {{"palette", 1}}), core::Error);  // OOD has 5
  EXPECT_THROW(MakeTask("RememberShape3-VLA-v0", {{"palette", 1}}), core::Error);
  EXPECT_THROW(MakeTask("ShellGameTouch-VLA-v0", {{"cue_stepz", 3}}), core::Error);
  EXPECT_THROW(MakeTask("ShellGameTouch-VLA-v0", {{"cue_min", 0}}), core::Error);
  EXPECT_THROW(MakeTask("InterceptSlow-VLA-v0", {{"v_min", 0.6}, {"v_max", 0.5}}), core::Error);
  EXPECT_THROW(MakeTask("TakeItBack-VLA-v0", {{"speed", 1}}), core::Error);
  EXPECT_THROW(MakeTask("InterceptFast-VLA-v0", {{"v_min", NAN}}), core::Error);
  try {
    MakeTask("InterceptMedium-VLA-v0", {{"speeed", 1}});
    FAIL() << "expected Error";
  } catch (const core::Error& e) {
    const std::string what = e.what();
    EXPECT_NE(what.find("unknown task parameter 'speeed'"), std::string::npos) << what;
    EXPECT_NE(what.find("v_max"), std::string::npos) << "lists the known keys: " << what;
  }
  EXPECT_EQ(MakeTask("InterceptSlow-VLA-v0", {{"horizon", 80}, {"render", 0}})->spec().horizon, 80);
  EXPECT_THROW(ParseTaskParams({"cue_steps"}), core::Error);
  EXPECT_THROW(ParseTaskParams({"cue_steps=abc"}), core::Error);
  EXPECT_EQ(ParseTaskParams({"cue_steps=10"}).at("cue_steps"), 10.0);
}

class BadActionTest : public ::testing::TestWithParam<std::string> {};

TEST_P(BadActionTest, NonFiniteActionsAreRefusedAndLargeOnesClipped) {
  auto task = MakeTask(GetParam(), {{"render", 0}});
  task->Reset(0);
  core::Action nan{};
  nan[2] = std::nanf("");
  try {
    task->Step(nan);
    FAIL() << "expected Error";
  } catch (const core::Error& e) {
    EXPECT_NE(std::string(e.what()).find("action[2]"), std::string::npos) << e.what();
  }
  core::Action inf{};
  inf[6] = INFINITY;
  EXPECT_THROW(task->Step(inf), core::Error);
  EXPECT_EQ(task->elapsed_steps(), 0) << "a rejected action must not advance the episode";
  // out-of-range values are clipped, not rejected (spec §1.3)
  core::Action big{};
  big.fill(50.0f);
  EXPECT_NO_THROW(task->Step(big));
  while (!task->done()) task->Step({});
  EXPECT_THROW(task->Step({}), core::Error);  // after the horizon
}

// one task per MuJoCo family (the two base classes and every family hook set)
INSTANTIATE_TEST_SUITE_P(OnePerFamily, BadActionTest,
                         ::testing::Values("RememberColor3-VLA-v0", "ShellGamePush-VLA-v0",
                                           "InterceptSlow-VLA-v0", "InterceptGrabFast-VLA-v0",
                                           "RotateStrictPosNeg-VLA-v0", "TakeItBack-VLA-v0"),
                         [](const auto& info) { return TestName(info.param); });

TEST(ProbeParamsTest, FixedPhaseLengthsExtendTheHorizon) {
  for (int n : {3, 5, 10, 20, 50, 100}) {
    auto task = MakeTask("RememberColor3-VLA-v0",
                         {{"cue_steps", n}, {"empty_steps", n}, {"render", 0}});
    EXPECT_EQ(task->spec().horizon, std::max(25, 2 * n + 15)) << n;
    task->Reset(5);
    EXPECT_EQ(task->episode_info().at("cue_steps"), n);
    EXPECT_EQ(task->episode_info().at("empty_steps"), n);
  }
  auto ood = MakeTask("RememberColor5-VLA-v0", {{"palette", 1}, {"render", 0}});
  EXPECT_EQ(ood->spec().params.at("num_candidates"), 5);
  // the colour-swap probe: 0 … 5 of RememberColor5's colours replaced (rendered: render_test)
  for (int k = 0; k <= 5; ++k)
    EXPECT_NO_THROW(MakeTask("RememberColor5-VLA-v0", {{"ood_colours", k}, {"render", 0}})) << k;
  EXPECT_THROW(MakeTask("RememberColor5-VLA-v0", {{"ood_colours", 6}, {"render", 0}}), core::Error);
  EXPECT_THROW(MakeTask("RememberColor3-VLA-v0", {{"ood_colours", 4}, {"render", 0}}), core::Error);
  EXPECT_THROW(MakeTask("RememberColor5-VLA-v0", {{"ood_colours", -1}, {"render", 0}}), core::Error);
  EXPECT_THROW(MakeTask("RememberColor5-VLA-v0", {{"ood_colours", 1}, {"palette", 1}, {"render", 0}}),
               core::Error);
  EXPECT_THROW(MakeTask("RememberShape3-VLA-v0", {{"ood_colours", 1}, {"render", 0}}), core::Error);
  EXPECT_THROW(MakeTask("RememberShapeAndColor3x3-VLA-v0", {{"ood_colours", 1}, {"render", 0}}),
               core::Error);
}

}  // namespace
}  // namespace muvla::sim
