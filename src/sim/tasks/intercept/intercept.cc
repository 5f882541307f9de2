#include "sim/tasks/intercept/intercept.h"

#include <algorithm>
#include <cmath>

#include "core/error.h"
#include "sim/tasks/common/expert_util.h"
#include "sim/tasks/common/shapes.h"
#include "sim/tasks/common/tabletop_task.h"

namespace muvla::sim {

namespace {

constexpr double kBallRadius = 0.02;
constexpr double kTargetRadius = 0.1;
constexpr double kSuccessDistance = 0.1;
constexpr double kGraspForce = 0.5;   // N per finger pad
constexpr double kPadHalf = 0.01;     // finger pad half-extent along the hand x axis
constexpr double kPaddleZ = 0.02;     // TCP height of the paddle / grasp (pad tips 11 mm up)
constexpr double kGrabBlock = 0.016 + kBallRadius;  // closed pads' half-thickness + ball radius
constexpr double kOverZ = 0.075;     // TCP height with the pad tips (9 mm below) over the ball
constexpr double kBaseX = -0.615;   // robot base x (spec §1.2)
constexpr double kGrabReach = 0.72;  // m, horizontal TCP reach from the base kept for the grasp
constexpr double kStoppedSpeed = 0.05;  // m/s: the paddle has stopped the ball (|v_x|, v_y)
constexpr double kTrackLead = 0.1;      // s of ball motion added to the tracking goal
constexpr double kStraddleTolerance = 0.008;  // m, TCP over the ball centre (pads 2 cm wide)
// m/s at t = 2: Intercept pushes balls slower than this (≈ 5/7 · 0.5, the fastest Slow ball
// once rolling) and deflects the others
constexpr double kPushBelowSpeed = 0.36;
constexpr double kDeflectAhead = 0.1;  // m: Intercept meets the ball this far before the target y
constexpr double kPushSide = 0.05;      // m, the waiting paddle's offset beside the ball's path
constexpr double kPushSpeed = 0.6;      // m/s, the ball speed toward the target to push up to
// InterceptGrab holding action: finger target 0.015 m, 5 mm inside the ball (≈ 5 N per pad,
// 10× the grasp threshold). A hard close (-1, ≈ 30 N) sinks the pads ~2 cm into the light
// ball's soft contacts.
constexpr float kGripAction = 0.0f;
constexpr float kCloseAction = -0.6f;  // closing (finger target 0)
constexpr int kHorizon = 60;
constexpr uint64_t kStreamScene = 1;
enum Object { kBall = 0, kTarget = 1 };

// The most negative y at which the experts meet the ball at x: -0.55, or less far where the
// arm's low reach (kGrabReach from the base, horizontally) ends sooner.
double ReachableY(double x) {
  const double dx = x - kBaseX;
  return std::max(-0.55, -std::sqrt(std::max(0.0, kGrabReach * kGrabReach - dx * dx)));
}

const char* SpeedName(BallSpeed s) {
  return s == BallSpeed::kSlow ? "Slow" : s == BallSpeed::kMedium ? "Medium" : "Fast";
}

class InterceptTask final : public TabletopTask {
 public:
  InterceptTask(BallSpeed speed, bool grab, const TaskParams& overrides)
      : TabletopTask(std::string(grab ? "InterceptGrab" : "Intercept") + SpeedName(speed) +
                         "-VLA-v0",
                     grab ? "InterceptGrab" : "Intercept",
                     grab ? "Intercept the rolling ball and grasp it to stop it."
                          : "Intercept the rolling ball by moving to its path and deflecting it "
                            "toward the target.",
                     kHorizon, /*success_terminates=*/false,
                     {{"v_min", 0.25 + 0.25 * int(speed)}, {"v_max", 0.5 + 0.25 * int(speed)}},
                     overrides),
        grab_(grab) {
    v_min_ = Param("v_min");
    v_max_ = Param("v_max");
    MUVLA_CHECK(0 < v_min_ && v_min_ <= v_max_, "{}: need 0 < v_min <= v_max", spec_.name);
    std::vector<SceneObject> objects;
    SceneObject ball;
    GeomSpec sphere;
    sphere.type = "sphere";
    sphere.size = {kBallRadius, 0, 0};
    ball.geoms = {sphere};
    ball.rgb = {1, 0, 0};
    objects.push_back(ball);
    if (!grab_) {
      SceneObject target;
      target.geoms = RingTarget(kTargetRadius, {194 / 255.0, 19 / 255.0, 22 / 255.0}, {1, 1, 1});
      target.mocap = true;
      objects.push_back(target);
    }
    Init(objects);
    Reset(0);
  }

  std::string phase() const override { return "act"; }
  std::map<std::string, double> episode_info() const override {
    return {{"ball_x0", ball0_[0]}, {"ball_y0", ball0_[1]}, {"ball_vx0", vel0_[0]},
            {"ball_vy0", vel0_[1]}, {"target_x", target_[0]}, {"target_y", target_[1]}};
  }
  core::Action ExpertAction() override;

 protected:
  void ResetEpisode(uint64_t seed, int /*forced_cue*/) override {
    core::Rng rng(core::DeriveSeed(seed, kStreamScene));
    ball0_ = {rng.Uniform(-0.35, -0.05), rng.Uniform(-0.9, -0.65), grab_ ? 0.02 : 0.04};
    vel0_ = {rng.Uniform(0, 0.05), rng.Uniform(v_min_, v_max_), 0};
    target_ = {ball0_[0] + 0.2, rng.Uniform(-0.2, 0.2), 0.001};
    SetFreePose(kBall, ball0_, {1, 0, 0, 0}, vel0_);
    if (!grab_) SetMocapPose(kTarget, target_);
    expert_ = {};
  }

  bool Evaluate(const core::Action& /*applied*/, float* reward) override {
    const auto b = ObjectPos(kBall);
    const TcpPose tcp = Tcp();
    const double d_tcp = std::sqrt((b[0] - tcp.pos[0]) * (b[0] - tcp.pos[0]) +
                                   (b[1] - tcp.pos[1]) * (b[1] - tcp.pos[1]) +
                                   (b[2] - tcp.pos[2]) * (b[2] - tcp.pos[2]));
    if (grab_) {
      const bool grasped = IsGrasping(object(kBall).body, kGraspForce);
      *reward = float((10 * (1 - std::tanh(3 * d_tcp)) + 200.0 * grasped) / 300.0);
      return grasped && ArmStatic();
    }
    const double d_goal = std::hypot(b[0] - target_[0], b[1] - target_[1]);
    *reward = float(5 * (1 - std::tanh(d_goal)) / 30.0);
    return d_goal < kSuccessDistance;
  }

 private:
  struct ExpertState {
    bool planned = false;
    bool decided = false;  // Intercept: `push` chosen
    bool push = false;     // Intercept: push the ball to the target instead of deflecting it
    bool oriented = false; // InterceptGrab: `quat` set
    int stage = 0;
    std::array<double, 3> paddle{0, 0, 0};  // TCP parking point on the ball's path
    std::array<double, 4> quat{1, 0, 0, 0};  // hand orientation with the jaw along `wall`
  };

  core::Action DeflectExpertAction();
  core::Action PushExpertAction();
  core::Action GrabExpertAction();
  double FingerOpening() const;

  bool grab_;
  double v_min_ = 0.25, v_max_ = 0.5;
  std::array<double, 3> ball0_{0, 0, 0}, vel0_{0, 0, 0}, target_{0, 0, 0};
  ExpertState expert_;
};

// Scripted expert (privileged: ball position and velocity).
//   Plan (once, at t = 2, after the drop): the meeting line y_m = max(-0.55, y + 0.8 s · v_y)
//   (reachable, and late enough for the arm to be there first; Intercept: at most the target's
//   y - kDeflectAhead); the ball's x there by linear prediction. The closed gripper is a paddle (2 cm × 3.2 cm) whose long face runs along the
//   jaw axis.
//   Intercept, ball rolling at ≥ kPushBelowSpeed at t = 2: the jaw runs along the line from the
//     meeting point to the target centre, so the ball (restitution 0) loses its normal velocity
//     and rolls along the face toward the target; the paddle parks 3 cm beyond the ball's centre
//     line on the far side of that face. Slower balls would stop short: PushExpertAction.
//   InterceptGrab: no wrist turn (a quarter turn takes ~35 steps at the drive limit): the jaw
//     stays along y, the direction of travel, and the closed paddle's narrow face (2 cm) stops
//     the ball on the meeting line, re-aimed every step at the ball's predicted x. Then lift the
//     pads over the ball, open above it (fingers on its -y and +y sides), descend to the ball's
//     centre height, close, and hold still.
core::Action InterceptTask::ExpertAction() {
  if (grab_) return GrabExpertAction();
  // a slow ball keeps too little speed along the paddle's face to reach the target in time
  // (decided once the drop has settled, at the first call from t = 2 on)
  if (!expert_.decided && t_ >= 2) {
    expert_.decided = true;
    expert_.push = ObjectLinVel(kBall)[1] < kPushBelowSpeed;
  }
  return expert_.push ? PushExpertAction() : DeflectExpertAction();
}

core::Action InterceptTask::DeflectExpertAction() {
  core::Action a{};
  if (done()) return a;
  const TcpPose tcp = Tcp();
  const auto b = ObjectPos(kBall);
  const auto v = ObjectLinVel(kBall);
  ExpertState& e = expert_;
  if (!e.planned) {
    if (t_ < 2) {
      a[6] = -1;
      return a;
    }
    const double vy = std::max(0.05, v[1]);
    // late enough for the arm to be there first, but short of the target's y by kDeflectAhead
    // (the deflected ball keeps only its speed along the face, ∝ the face's y component)
    const double y_m = std::max(-0.55, std::min(b[1] + 0.8 * vy, target_[1] - kDeflectAhead));
    const double x_m = b[0] + v[0] * (y_m - b[1]) / vy;
    const double dx = target_[0] - x_m, dy = target_[1] - y_m;
    const double n = std::hypot(dx, dy);
    const std::array<double, 2> wall{dx / n, dy / n};
    // face normal toward the incoming ball (negative y component); the paddle sits behind it
    std::array<double, 2> normal{-wall[1], wall[0]};
    if (normal[1] > 0) normal = {-normal[0], -normal[1]};
    const double back = kPadHalf + kBallRadius;
    e.paddle = {x_m - normal[0] * back, y_m - normal[1] * back, kPaddleZ};
    e.quat = JawAlong(wall);
    e.planned = true;
  }
  a[6] = -1;
  SetPosition(&a, FunnelGoal(tcp.pos, e.paddle, 1.0, 0.10), tcp.pos, 1.0);
  SetRotation(&a, tcp.quat, e.quat);
  return a;
}

// Intercept, slow balls: wait beside the ball's path (robot side, jaw along the line to the
// target so the pads' narrow outer face is the pusher), let the ball roll past, then follow it
// from behind and push it toward the target centre, re-aimed every step (the behind point is
// on the line target → ball), until it rolls toward the target at kPushSpeed.
core::Action InterceptTask::PushExpertAction() {
  core::Action a{};
  if (done()) return a;
  const TcpPose tcp = Tcp();
  const auto b = ObjectPos(kBall);
  const auto v = ObjectLinVel(kBall);
  ExpertState& e = expert_;
  a[6] = -1;
  const std::array<double, 2> lead{b[0] + kTrackLead * v[0], b[1] + kTrackLead * v[1]};
  const double gx = target_[0] - lead[0], gy = target_[1] - lead[1];
  const double gn = std::max(1e-6, std::hypot(gx, gy));
  const std::array<double, 2> d{gx / gn, gy / gn};  // toward the target
  if (!e.planned) {
    e.paddle[1] = std::max(ReachableY(b[0]), b[1] + 0.2);
    e.planned = true;
  }
  if (e.stage == 0) {  // wait beside the path until the ball has rolled past
    const double vy = std::max(0.05, v[1]);
    const double x_path = b[1] < e.paddle[1] ? b[0] + v[0] * (e.paddle[1] - b[1]) / vy : b[0];
    e.paddle[0] = x_path - kPushSide;
    e.paddle[2] = kPaddleZ;
    SetPosition(&a, FunnelGoal(tcp.pos, e.paddle, 1.0, 0.10), tcp.pos, 1.0);
    e.quat = JawAlong(d);
    if (b[1] > tcp.pos[1] + 0.01) e.stage = 1;
  } else {  // follow from behind and push
    const double along = v[0] * d[0] + v[1] * d[1];
    const double back = kGrabBlock - (along < kPushSpeed ? 0.01 : -0.005);
    const std::array<double, 3> goal{lead[0] - d[0] * back, lead[1] - d[1] * back, kPaddleZ};
    SetPosition(&a, goal, tcp.pos, 1.0);
    e.quat = JawAlong(d);
  }
  SetRotation(&a, tcp.quat, e.quat);
  return a;
}

core::Action InterceptTask::GrabExpertAction() {
  core::Action a{};
  if (done()) return a;
  const TcpPose tcp = Tcp();
  const auto b = ObjectPos(kBall);
  const auto v = ObjectLinVel(kBall);
  ExpertState& e = expert_;
  if (!e.oriented) {
    e.quat = JawAlong({0, 1});
    e.oriented = true;
  }
  a[6] = -1;
  const double dxy = std::hypot(b[0] - tcp.pos[0], b[1] - tcp.pos[1]);
  if (e.stage == 0) {  // wait on the meeting line with the paddle's narrow face toward the ball
    if (t_ >= 2) {
      if (!e.planned) {
        // the stopped ball bounces back a little: meet it well inside the arm's reach
        e.paddle[1] = std::max(ReachableY(b[0]), b[1] + 0.8 * std::max(0.05, v[1])) + kGrabBlock;
        e.planned = true;
      }
      const double vy = std::max(0.05, v[1]);
      const double y_contact = e.paddle[1] - kGrabBlock;
      e.paddle[0] = b[1] < y_contact ? b[0] + v[0] * (y_contact - b[1]) / vy : b[0];
      e.paddle[2] = kPaddleZ;
      SetPosition(&a, FunnelGoal(tcp.pos, e.paddle, 1.0, 0.10), tcp.pos, 1.0);
      // stopped (or bouncing back slowly) at the paddle
      const bool stopped = std::abs(v[0]) < kStoppedSpeed && v[1] < kStoppedSpeed;
      if (stopped && dxy < 0.06 && b[1] < tcp.pos[1] && b[2] < 0.03) e.stage = 1;
    }
  } else if (e.stage == 1) {  // back off along +y first: lifting in contact would spin it
    const std::array<double, 3> away{e.paddle[0], b[1] + kGrabBlock + 0.02, kPaddleZ};
    SetPosition(&a, away, tcp.pos, 1.0, 0.3);
    if (tcp.pos[1] - b[1] > kGrabBlock + 0.01) e.stage = 2;
  } else if (e.stage == 2) {  // lift the closed pads clear of the ball's top
    const std::array<double, 3> up{tcp.pos[0], tcp.pos[1], kOverZ};
    SetPosition(&a, up, tcp.pos, 1.0);
    if (tcp.pos[2] > kOverZ - 0.01) e.stage = 3;
  }
  // the released ball may roll on slowly: track it with a lead (the arm covers only part of a
  // commanded step within the step)
  const std::array<double, 2> lead{b[0] + kTrackLead * v[0], b[1] + kTrackLead * v[1]};
  if (e.stage == 3) {  // over the ball, open
    a[6] = 1;
    SetPosition(&a, {lead[0], lead[1], kOverZ}, tcp.pos, 1.0);
    if (dxy < kStraddleTolerance && FingerOpening() > 0.07) e.stage = 4;
  } else if (e.stage == 4) {  // descend around it
    a[6] = 1;
    SetPosition(&a, {lead[0], lead[1], kPaddleZ}, tcp.pos, 1.0);
    if (tcp.pos[2] < kPaddleZ + 0.004) e.stage = 5;
  } else if (e.stage >= 5) {  // close, hold still
    if (e.stage == 5 && FingerOpening() < 2 * kBallRadius + 0.002) e.stage = 6;  // on the ball
    a[6] = e.stage == 5 ? kCloseAction : kGripAction;
  }
  SetRotation(&a, tcp.quat, e.quat);
  return a;
}

double InterceptTask::FingerOpening() const {
  const mjData* d = data();
  return d->qpos[panda().finger_qpos_adr[0]] + d->qpos[panda().finger_qpos_adr[1]];
}

}  // namespace

std::unique_ptr<Task> MakeInterceptTask(BallSpeed speed, bool grab, const TaskParams& overrides) {
  return std::make_unique<InterceptTask>(speed, grab, overrides);
}

}  // namespace muvla::sim
