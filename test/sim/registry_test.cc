// Registry sweep (STYLE practice 2): every Remember* task loads without MuJoCo warnings, resets
// deterministically, declares and delivers the observation/action shapes of spec §1.3/§1.5,
// follows the phase timing of §1.6, and its scripted expert solves it; plus the bad-input
// contract (unknown task, unknown parameter, wrong action length, NaN, step after the end).
#include <cmath>

#include "core/error.h"
#include "sim/task_util.h"
#include "sim_fixture.h"

namespace muvla::sim {
namespace {

using testing::MujocoTaskNames;
using testing::StrictMujocoTest;

class RegistrySweep : public StrictMujocoTest, public ::testing::WithParamInterface<std::string> {};

TEST_P(RegistrySweep, LoadsResetsDeterministicallyWithDeclaredShapes) {
  auto task = MakeTask(GetParam());
  const TaskSpec& spec = task->spec();
  EXPECT_EQ(spec.name, GetParam());
  EXPECT_EQ(spec.horizon, 25);
  EXPECT_FALSE(spec.success_terminates);
  EXPECT_FALSE(spec.instruction.empty());
  const core::Observation a = task->Reset(4242424242ULL);
  const core::Observation b = task->Reset(4242424242ULL);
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
  EXPECT_EQ(a.phase, "cue");
  EXPECT_EQ(a.instruction, spec.instruction);
  // TCP near (-0.07, 0, 0.32), pointing down, fingers open (spec §1.2)
  EXPECT_NEAR(a.proprio[0], -0.07, 0.03);
  EXPECT_NEAR(a.proprio[1], 0.0, 0.03);
  EXPECT_NEAR(a.proprio[2], 0.32, 0.03);
  EXPECT_NEAR(std::abs(a.proprio[3]), M_PI, 0.1);
  EXPECT_NEAR(a.proprio[6], 0.08, 1e-6);
  // a different seed gives a different episode
  task->Reset(7);
  const auto info7 = task->episode_info();
  const core::Observation c = task->Reset(8);
  EXPECT_NE(c.proprio, a.proprio);
  (void)info7;
  ExpectNoDataWarnings(*task);
}

TEST_P(RegistrySweep, PhaseTimingAndActionFreezing) {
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

TEST_P(RegistrySweep, ExpertSolvesSmallSeedSet) {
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
  EXPECT_GE(successes, kSeeds * 95 / 100) << GetParam();
  ExpectNoDataWarnings(*task);
}

TEST_P(RegistrySweep, ExpertIsDeterministic) {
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

INSTANTIATE_TEST_SUITE_P(AllTasks, RegistrySweep, ::testing::ValuesIn(MujocoTaskNames()),
                         [](const auto& info) {
                           std::string n = info.param;
                           for (char& ch : n) if (!std::isalnum(static_cast<unsigned char>(ch))) ch = '_';
                           return n;
                         });

TEST(RegistryTest, HasTheNineRememberTasksInOrder) {
  const std::vector<std::string> expected = {
      "RememberColor3-VLA-v0",          "RememberColor5-VLA-v0",
      "RememberColor9-VLA-v0",          "RememberShape3-VLA-v0",
      "RememberShape5-VLA-v0",          "RememberShape9-VLA-v0",
      "RememberShapeAndColor3x2-VLA-v0", "RememberShapeAndColor3x3-VLA-v0",
      "RememberShapeAndColor5x3-VLA-v0"};
  EXPECT_EQ(MujocoTaskNames(), expected);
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
  EXPECT_THROW(ParseTaskParams({"cue_steps"}), core::Error);
  EXPECT_THROW(ParseTaskParams({"cue_steps=abc"}), core::Error);
  EXPECT_EQ(ParseTaskParams({"cue_steps=10"}).at("cue_steps"), 10.0);
}

TEST(BadInputTest, ActionsMustBeFiniteAndSevenLong) {
  auto task = MakeTask("RememberColor3-VLA-v0", {{"render", 0}});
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
  EXPECT_THROW(ActionFromVector({0, 0, 0}), core::Error);
  EXPECT_THROW(ActionFromVector(std::vector<float>(8, 0.0f)), core::Error);
  EXPECT_THROW(ActionFromVector({0, 0, 0, 0, 0, std::nanf(""), 0}), core::Error);
  EXPECT_NO_THROW(ActionFromVector(std::vector<float>(7, 0.5f)));
  // out-of-range values are clipped, not rejected (spec §1.3)
  core::Action big{};
  big.fill(50.0f);
  EXPECT_NO_THROW(task->Step(big));
  while (!task->done()) task->Step({});
  EXPECT_THROW(task->Step({}), core::Error);  // after the horizon
}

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
}

}  // namespace
}  // namespace muvla::sim
