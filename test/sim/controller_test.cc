// Controller tests for the pd_ee_delta_pose mapping (spec §1.3) on the capsule Panda.
//
// Tolerances (stated here, checked below):
//   - IK: the joint targets of one action put the TCP (by forward kinematics) within 1 mm and
//     0.01 rad of the commanded pose (current pose + Δ);
//   - tracking: a commanded Δposition of 0.05 m, held as an absolute goal by re-commanding the
//     remaining error each step, is reached within 5 mm after 10 steps, with the arm static
//     (max |q̇| ≤ 0.2) and the orientation within 0.05 rad of the start;
//   - the first step moves the TCP along the commanded direction (cosine ≥ 0.9);
//   - zero actions hold the pose within 1 mm over 20 steps (gravity compensation);
//   - the gripper maps -1, 0, +1 to finger targets -0.01 (closed at 0: opening within 2 mm
//     of 0 while squeezing), 0.015, 0.04 (openings 0.03 and 0.08 within 2 mm);
//   - rotation sign: +Δyaw turns the TCP counter-clockwise seen from above.
#include <cmath>

#include "sim/panda.h"
#include "sim_fixture.h"

namespace muvla::sim {
namespace {

using testing::StrictMujocoTest;

class ControllerTest : public StrictMujocoTest {
 protected:
  void SetUp() override {
    StrictMujocoTest::SetUp();
    // no cue/empty freezing: the first step is already free
    task_ = MakeTask("RememberColor3-VLA-v0",
                     {{"cue_steps", 1}, {"empty_min", 0}, {"empty_max", 0}, {"render", 0}, {"horizon", 80}});
    t_ = dynamic_cast<CueRecallTask*>(task_.get());
    ASSERT_NE(t_, nullptr);
    task_->Reset(3);
    task_->Step({});  // leave the 1-step cue phase
    ASSERT_EQ(task_->phase(), "act");
  }
  TcpPose Tcp() const { return ReadTcp(t_->model(), t_->data(), t_->panda()); }
  static double Dist(const std::array<double, 3>& a, const std::array<double, 3>& b) {
    return std::sqrt((a[0] - b[0]) * (a[0] - b[0]) + (a[1] - b[1]) * (a[1] - b[1]) +
                     (a[2] - b[2]) * (a[2] - b[2]));
  }
  static double Angle(const std::array<double, 4>& a, const std::array<double, 4>& b) {
    const auto v = RotationActionBetween(a, b);
    return kRotScale * std::sqrt(v[0] * v[0] + v[1] * v[1] + v[2] * v[2]);
  }
  std::unique_ptr<Task> task_;
  CueRecallTask* t_ = nullptr;
};

TEST_F(ControllerTest, IkTargetsReachTheCommandedPose) {
  const mjModel* m = t_->model();
  MjDataPtr scratch(mj_makeData(m)), fk(mj_makeData(m));
  const TcpPose start = Tcp();
  core::Action a{0.5f, -0.3f, -0.4f, 0.2f, -0.1f, 0.3f, 0.0f};
  JointTargets targets;
  ApplyEeDeltaPose(m, t_->data(), scratch.get(), t_->panda(), a, &targets);
  mj_copyData(fk.get(), m, t_->data());
  for (int i = 0; i < kArmDof; ++i) fk->qpos[t_->panda().qpos_adr[i]] = targets[i];
  mj_kinematics(m, fk.get());
  const TcpPose reached = ReadTcp(m, fk.get(), t_->panda());
  const std::array<double, 3> want = {start.pos[0] + 0.05, start.pos[1] - 0.03,
                                      start.pos[2] - 0.04};
  EXPECT_LT(Dist(reached.pos, want), 1e-3);
  // commanded rotation: static XYZ Euler (0.02·|r|-normalised... here |r| < 1: ×0.1 rad)
  const auto rot = RotationActionBetween(start.quat, reached.quat);
  EXPECT_NEAR(rot[0], 0.2, 0.1);
  EXPECT_NEAR(rot[1], -0.1, 0.1);
  EXPECT_NEAR(rot[2], 0.3, 0.1);
  EXPECT_NEAR(targets[kArmDof], 0.015, 1e-9);
  EXPECT_NEAR(targets[kArmDof + 1], 0.015, 1e-9);
}

TEST_F(ControllerTest, CommandedDeltaPositionIsTracked) {
  const TcpPose start = Tcp();
  const std::array<double, 3> goal = {start.pos[0] + 0.05, start.pos[1], start.pos[2]};
  core::Action first{0.5f, 0, 0, 0, 0, 0, 0};
  task_->Step(first);
  const TcpPose after1 = Tcp();
  const double moved[3] = {after1.pos[0] - start.pos[0], after1.pos[1] - start.pos[1],
                           after1.pos[2] - start.pos[2]};
  const double norm = std::sqrt(moved[0] * moved[0] + moved[1] * moved[1] + moved[2] * moved[2]);
  ASSERT_GT(norm, 0.005);
  EXPECT_GE(moved[0] / norm, 0.9);
  for (int k = 1; k < 10; ++k) {
    const TcpPose p = Tcp();
    core::Action a{};
    for (int i = 0; i < 3; ++i) a[i] = float((goal[i] - p.pos[i]) / kPosScale);
    task_->Step(a);
  }
  EXPECT_LT(Dist(Tcp().pos, goal), 0.005);
  EXPECT_LT(Angle(start.quat, Tcp().quat), 0.05);
  EXPECT_LE(ArmMaxQvel(t_->data(), t_->panda()), kStaticQvel);
}

TEST_F(ControllerTest, ZeroActionsHoldThePose) {
  for (int k = 0; k < 5; ++k) task_->Step({});  // let the gripper settle at 0.015
  const TcpPose start = Tcp();
  for (int k = 0; k < 20; ++k) task_->Step({});
  EXPECT_LT(Dist(Tcp().pos, start.pos), 1e-3);
  EXPECT_LT(Angle(start.quat, Tcp().quat), 0.005);
}

TEST_F(ControllerTest, GripperMapping) {
  const mjData* d = t_->data();
  const auto& ids = t_->panda();
  auto fingers = [&] { return d->qpos[ids.finger_qpos_adr[0]] + d->qpos[ids.finger_qpos_adr[1]]; };
  for (int k = 0; k < 10; ++k) task_->Step({0, 0, 0, 0, 0, 0, 1});
  EXPECT_NEAR(fingers(), 0.08, 2e-3);
  for (int k = 0; k < 10; ++k) task_->Step({});
  EXPECT_NEAR(fingers(), 0.03, 2e-3);
  for (int k = 0; k < 10; ++k) task_->Step({0, 0, 0, 0, 0, 0, -1});
  EXPECT_NEAR(fingers(), 0.0, 2e-3);  // the -0.01 target squeezes against the 0 limit
  // proprio reports the opening
  const float opening = task_->Step({0, 0, 0, 0, 0, 0, -1}).observation.proprio[6];
  EXPECT_NEAR(opening, fingers(), 1e-6);
}

TEST_F(ControllerTest, PositiveYawIsCounterClockwiseFromAbove) {
  const double yaw0 = QuatToRpy(Tcp().quat)[2];
  for (int k = 0; k < 3; ++k) task_->Step({0, 0, 0, 0, 0, 1, 0});
  double dyaw = QuatToRpy(Tcp().quat)[2] - yaw0;
  dyaw = std::atan2(std::sin(dyaw), std::cos(dyaw));
  EXPECT_GT(dyaw, 0.1);
  EXPECT_LT(dyaw, 0.3 + 1e-3);  // at most 0.1 rad per step
}

}  // namespace
}  // namespace muvla::sim
