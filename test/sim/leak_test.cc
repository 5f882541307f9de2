// Leak test (spec §1.9, §1.12): for every Remember* and ShellGame task, two resets with the same seed that
// differ only in the hidden answer (Task::ResetCounterfactual) must give bit-identical
// observations — both camera images and proprio — at every step after the cue phase when the
// actions are zero. As a check that the test can fail, the cue frames must differ. ShellGame's
// hidden answer is the cup that covers the ball (the ball is visible only during the cue).
#include "sim_fixture.h"

namespace muvla::sim {
namespace {

using testing::RememberTaskNames;
using testing::TestName;

// Remember* and ShellGame: the tasks with a hidden answer (spec §1.12).
std::vector<std::string> TasksWithAHiddenAnswer() {
  std::vector<std::string> names = RememberTaskNames();
  for (const char* n : {"ShellGameTouch-VLA-v0", "ShellGamePush-VLA-v0", "ShellGamePick-VLA-v0"})
    names.push_back(n);
  return names;
}
using testing::StrictMujocoTest;

class LeakTest : public StrictMujocoTest, public ::testing::WithParamInterface<std::string> {};

std::vector<core::Observation> ZeroActionEpisode(Task* task, const core::Observation& first) {
  std::vector<core::Observation> obs{first};
  while (!task->done()) obs.push_back(task->Step({}).observation);
  return obs;
}

TEST_P(LeakTest, ObservationsAfterTheCueDoNotDependOnTheAnswer) {
  auto a = MakeTask(GetParam());
  auto b = MakeTask(GetParam());
  a->Reset(0);
  const int n = int(a->episode_info().count("num_candidates")
                        ? a->episode_info().at("num_candidates")
                        : a->spec().params.at("num_candidates"));
  for (uint64_t seed : {11u, 12u}) {
    const core::Observation a0 = a->Reset(seed);
    const int target = int(a->episode_info().at("target"));
    const int cue = int(a->episode_info().at("cue_steps"));
    const std::vector<core::Observation> oa = ZeroActionEpisode(a.get(), a0);
    for (int other : {(target + 1) % n, (target + n - 1) % n}) {
      const core::Observation b0 = b->ResetCounterfactual(seed, other);
      ASSERT_EQ(int(b->episode_info().at("target")), other);
      ASSERT_EQ(int(b->episode_info().at("cue_steps")), cue) << "only the answer may change";
      const std::vector<core::Observation> ob = ZeroActionEpisode(b.get(), b0);
      ASSERT_EQ(oa.size(), ob.size());
      EXPECT_NE(oa[0].camera("base").pixels, ob[0].camera("base").pixels)
          << "the cue must be visible (seed " << seed << ")";
      for (size_t t = size_t(cue); t < oa.size(); ++t) {
        EXPECT_EQ(oa[t].phase, ob[t].phase) << "t=" << t;
        EXPECT_EQ(oa[t].proprio, ob[t].proprio) << "seed " << seed << " t=" << t;
        for (size_t c = 0; c < oa[t].cameras.size(); ++c) {
          EXPECT_TRUE(oa[t].cameras[c].second == ob[t].cameras[c].second)
              << "camera " << oa[t].cameras[c].first << " leaks the answer at t=" << t
              << " (seed " << seed << ", answers " << target << " vs " << other << ")";
        }
      }
    }
  }
  ExpectNoDataWarnings(*a);
  ExpectNoDataWarnings(*b);
}

INSTANTIATE_TEST_SUITE_P(AllTasks, LeakTest, ::testing::ValuesIn(TasksWithAHiddenAnswer()),
                         [](const auto& info) { return TestName(info.param); });

}  // namespace
}  // namespace muvla::sim
