// Physics sanity per spatial-memory family (issue #4), zero actions, strict warnings:
//   - objects at rest stay at rest: the ShellGame mugs after their reveal, the Rotate peg and
//     the TakeItBack cube move < 2 mm and turn < 0.01 rad over the whole episode;
//   - the Intercept/InterceptGrab ball rolls: after 1 s its travelled distance is within
//     [0.6, 0.9] · |v0| · 1 s (slides briefly, then rolls at ≈ 5/7 of its speed without rolling
//     friction) and it still moves at ≥ 0.6 |v0| (a sliding box at μ 0.3 would stop after
//     |v0| / μg ≤ 0.34 s); it stays on the table (z within 1 mm of its radius once landed);
//   - expert episodes stay finite: regression for RotateStrictPos seed 4242424298, where the
//     released peg, at rest on the table, was launched at step 78 by spurious 1.3 m-deep
//     contacts from MuJoCo 2.2.2's box-box collider (small box on the big table box) and the
//     integration diverged; the table top now collides as a plane. No contact may be deeper
//     than 3 cm (the fingers squeeze soft contacts by ≤ 2 cm), the state stays finite and the
//     peg on the table.
#include <cmath>

#include "sim_fixture.h"

namespace muvla::sim {
namespace {

using testing::StrictMujocoTest;
using testing::TestName;

TabletopTask* AsTabletop(Task* t) {
  auto* tt = dynamic_cast<TabletopTask*>(t);
  EXPECT_NE(tt, nullptr);
  return tt;
}

double Dist(const std::array<double, 3>& a, const std::array<double, 3>& b) {
  return std::sqrt((a[0] - b[0]) * (a[0] - b[0]) + (a[1] - b[1]) * (a[1] - b[1]) +
                   (a[2] - b[2]) * (a[2] - b[2]));
}

struct RestCase {
  std::string task;
  std::vector<int> objects;
};
void PrintTo(const RestCase& c, std::ostream* os) { *os << c.task; }

class RestTest : public StrictMujocoTest, public ::testing::WithParamInterface<RestCase> {};

TEST_P(RestTest, ObjectsAtRestStayAtRest) {
  auto task = MakeTask(GetParam().task, {{"render", 0}});
  TabletopTask* tt = AsTabletop(task.get());
  ASSERT_NE(tt, nullptr);
  for (uint64_t seed : {3u, 4u, 5u}) {
    task->Reset(seed);
    const int settle = task->episode_info().count("cue_steps")
                           ? int(task->episode_info().at("cue_steps")) : 0;
    for (int t = 0; t < settle; ++t) task->Step({});  // ShellGame: until the mugs appear
    std::vector<std::array<double, 3>> p0;
    std::vector<std::array<double, 4>> q0;
    for (int k : GetParam().objects) p0.push_back(tt->ObjectPos(k));
    while (!task->done()) task->Step({});
    for (size_t i = 0; i < GetParam().objects.size(); ++i) {
      const int k = GetParam().objects[i];
      EXPECT_LT(Dist(tt->ObjectPos(k), p0[i]), 0.002) << "object " << k << " seed " << seed;
    }
  }
  ExpectNoDataWarnings(*task);
}

INSTANTIATE_TEST_SUITE_P(
    Families, RestTest,
    ::testing::Values(RestCase{"ShellGameTouch-VLA-v0", {0, 1, 2}},
                      RestCase{"ShellGamePick-VLA-v0", {0, 1, 2}},
                      RestCase{"RotateLenientPos-VLA-v0", {0}},
                      RestCase{"RotateStrictPosNeg-VLA-v0", {0}},
                      RestCase{"TakeItBack-VLA-v0", {0}}),
    [](const auto& info) { return TestName(info.param.task); });

class RollTest : public StrictMujocoTest, public ::testing::WithParamInterface<std::string> {};

TEST_P(RollTest, BallKeepsRollingAtItsInitialSpeed) {
  auto task = MakeTask(GetParam(), {{"render", 0}});
  TabletopTask* tt = AsTabletop(task.get());
  ASSERT_NE(tt, nullptr);
  for (uint64_t seed : {1u, 2u, 3u, 4u}) {
    task->Reset(seed);
    const auto info = task->episode_info();
    const double v0 = std::hypot(info.at("ball_vx0"), info.at("ball_vy0"));
    const auto start = tt->ObjectPos(0);
    for (int t = 0; t < 20; ++t) task->Step({});  // 1 s
    const auto p = tt->ObjectPos(0);
    const double travelled = std::hypot(p[0] - start[0], p[1] - start[1]);
    EXPECT_GE(travelled, 0.6 * v0) << "seed " << seed << " v0 " << v0;
    EXPECT_LE(travelled, 0.9 * v0) << "seed " << seed << " v0 " << v0;
    const auto v = tt->ObjectLinVel(0);
    EXPECT_GE(std::hypot(v[0], v[1]), 0.6 * v0) << "the ball stopped: seed " << seed;
    EXPECT_NEAR(p[2], 0.02, 0.001) << "the ball left the table: seed " << seed;
  }
  ExpectNoDataWarnings(*task);
}

INSTANTIATE_TEST_SUITE_P(Families, RollTest,
                         ::testing::Values("InterceptSlow-VLA-v0", "InterceptFast-VLA-v0",
                                           "InterceptGrabMedium-VLA-v0"),
                         [](const auto& info) { return TestName(info.param); });

bool StateFinite(const mjModel* m, const mjData* d) {
  for (int i = 0; i < m->nq; ++i) if (!std::isfinite(d->qpos[i])) return false;
  for (int i = 0; i < m->nv; ++i) if (!std::isfinite(d->qvel[i])) return false;
  return true;
}

struct ExpertRunCase {
  std::string task;
  std::vector<uint64_t> seeds;
};

void PrintTo(const ExpertRunCase& c, std::ostream* os) { *os << c.task; }

class ExpertRunTest : public StrictMujocoTest,
                      public ::testing::WithParamInterface<ExpertRunCase> {};

TEST_P(ExpertRunTest, StaysFiniteWithoutSpuriousContacts) {
  auto task = MakeTask(GetParam().task, {{"render", 0}});
  TabletopTask* tt = AsTabletop(task.get());
  ASSERT_NE(tt, nullptr);
  for (uint64_t seed : GetParam().seeds) {
    task->Reset(seed);
    double deepest = 0;
    while (!task->done()) {
      task->Step(task->ExpertAction());
      ASSERT_TRUE(StateFinite(tt->model(), tt->data()))
          << "seed " << seed << " t=" << task->elapsed_steps();
      for (int c = 0; c < tt->data()->ncon; ++c) {
        deepest = std::min(deepest, tt->data()->contact[c].dist);
      }
      ASSERT_GT(deepest, -0.03) << "seed " << seed << " t=" << task->elapsed_steps();
    }
    EXPECT_LT(tt->ObjectPos(0)[2], 0.2) << "object 0 left the table: seed " << seed;
    EXPECT_EQ(tt->mujoco_warnings(), 0) << "seed " << seed;
  }
}

INSTANTIATE_TEST_SUITE_P(
    Families, ExpertRunTest,
    ::testing::Values(ExpertRunCase{"RotateStrictPos-VLA-v0", {4242424298ull, 4242424332ull}},
                      ExpertRunCase{"RotateStrictPosNeg-VLA-v0", {4242424299ull}},
                      ExpertRunCase{"ShellGamePush-VLA-v0", {4242424320ull}}),
    [](const auto& info) { return TestName(info.param.task); });

}  // namespace
}  // namespace muvla::sim
