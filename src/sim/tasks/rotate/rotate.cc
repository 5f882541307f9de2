#include "sim/tasks/rotate/rotate.h"

#include <algorithm>
#include <cmath>

#include "core/error.h"
#include "sim/tasks/common/expert_util.h"
#include "sim/tasks/common/tabletop_task.h"

namespace muvla::sim {

double RoundToHalf(double v) {
  if (v == 0 || !std::isfinite(v)) return v;
  int e = 0;
  const double m = std::frexp(v, &e);  // v = m · 2^e, |m| in [0.5, 1)
  // binary16 has 11 significant bits (normal numbers, |v| ≥ 2^-14)
  return std::ldexp(std::nearbyint(std::ldexp(m, 11)), e - 11);
}

namespace {

constexpr double kPegHalfLength = 0.12;
constexpr double kPegHalfWidth = 0.025;
constexpr double kAngleThreshold = 0.1;
constexpr double kCentreTolerance = 0.05;
constexpr double kGraspZ = 0.03;    // TCP height of the centre grasp (peg centre at 0.025)
constexpr double kAboveZ = 0.10;    // approach height
// Lenient push turn (PushTurnAction)
constexpr double kTwistBudget = 2.0;    // rad of wrist rotation (alignment + turn) that fits in
                                        // Lenient's 60 steps at ≈ 0.045 rad/step
constexpr double kPushRadius = 0.10;    // push point from the peg centre (2 cm from its end)
constexpr double kPaddleHalf = 0.016;   // closed pads' half-extent (≤ 1.6 cm in any direction)
constexpr double kPushTurnZ = 0.025;    // TCP height (pad tips 1.6 cm above the table)
constexpr double kPushGain = 0.1;       // push depth per rad of remaining error
constexpr double kPushMaxDepth = 0.04;  // m past the face commanded per step (push speed)
constexpr double kTurnDone = 0.03;      // rad: stop pushing
constexpr double kTurnRetry = 0.08;     // rad: error after the stop that restarts the push
constexpr double kBaseX = -0.615;       // robot base x (spec §1.2)
enum Stream : uint64_t { kStreamPose = 1, kStreamTarget = 2 };
enum Object { kPeg = 0 };

using Vec3 = std::array<double, 3>;
using Quat = std::array<double, 4>;

Quat Compose(double yaw, const Quat& q) {  // Rz(yaw) · q
  const mjtNum zaxis[3] = {0, 0, 1};
  mjtNum rz[4], out[4];
  mju_axisAngle2Quat(rz, zaxis, yaw);
  mju_mulQuat(out, rz, q.data());
  return {out[0], out[1], out[2], out[3]};
}

class RotateTask final : public TabletopTask {
 public:
  RotateTask(bool strict, bool posneg, const TaskParams& overrides)
      : TabletopTask(std::string("Rotate") + (strict ? "Strict" : "Lenient") +
                         (posneg ? "PosNeg" : "Pos") + "-VLA-v0",
                     "Rotate", Instruction(strict, 0), strict ? 90 : 60,
                     /*success_terminates=*/false, {{"target", 0}}, overrides),
        strict_(strict),
        posneg_(posneg) {
    fixed_target_ = Param("target");
    MUVLA_CHECK(std::abs(fixed_target_) <= M_PI, "{}: target must lie in [-π, π]", spec_.name);
    SceneObject peg;
    GeomSpec box;
    box.type = "box";
    box.size = {kPegHalfLength, kPegHalfWidth, kPegHalfWidth};
    peg.geoms = {box};
    peg.rgb = {12 / 255.0, 42 / 255.0, 160 / 255.0};
    Init({peg});
    Reset(0);
  }

  std::string phase() const override { return "act"; }
  std::map<std::string, double> episode_info() const override {
    return {{"target", target_}, {"target_deg", TargetDegrees()}, {"theta0", theta0_},
            {"peg_x0", peg0_[0]}, {"peg_y0", peg0_[1]}};
  }
  core::Action ExpertAction() override;
  core::Action PushTurnAction();

  // Peg yaw relative to its start and the signed remaining error (spec §5 angle measurement).
  double RelativeAngle() const { return WrapAngle(QuatYaw(ObjectQuat(kPeg)) - theta0_); }
  double AngleError() const { return WrapAngle(target_ - RelativeAngle()); }

 protected:
  void ResetEpisode(uint64_t seed, int /*forced_cue*/) override {
    core::Rng pose_rng(core::DeriveSeed(seed, kStreamPose));
    peg0_ = {pose_rng.Uniform(-0.1, 0.1), pose_rng.Uniform(-0.1, 0.1), kPegHalfWidth};
    theta0_ = pose_rng.Uniform(0, 2 * M_PI);
    core::Rng target_rng(core::DeriveSeed(seed, kStreamTarget));
    double target = 0;
    if (posneg_) {
      const double r = target_rng.Uniform(0, 1);
      const double magnitude = 0.1 + r * (M_PI / 4 - 0.1);
      target = r > 0.5 ? magnitude : -magnitude;
    } else {
      target = target_rng.Uniform(0.1, M_PI / 2);
    }
    if (fixed_target_ != 0) target = fixed_target_;
    target_ = RoundToHalf(target);
    SetFreePose(kPeg, peg0_, YawQuat(theta0_));
    set_instruction(Instruction(strict_, int(TargetDegrees())));
    expert_ = {};
  }

  bool Evaluate(const core::Action& /*applied*/, float* reward) override {
    const Vec3 p = ObjectPos(kPeg);
    const Vec3 tcp = Tcp().pos;
    const double d = std::sqrt((p[0] - tcp[0]) * (p[0] - tcp[0]) +
                               (p[1] - tcp[1]) * (p[1] - tcp[1]) +
                               (p[2] - tcp[2]) * (p[2] - tcp[2]));
    const double err = std::abs(AngleError());
    const bool angle_ok = err < kAngleThreshold;
    const bool is_static = ArmStatic();
    const double dx = std::abs(p[0] - peg0_[0]), dy = std::abs(p[1] - peg0_[1]);
    const bool position_ok = dx < kCentreTolerance && dy < kCentreTolerance;
    if (strict_) {
      double r = 0.5 * std::exp(-3 * d);
      if (d < 0.04) {
        r += 5 * std::exp(-5 * dx) + 5 * std::exp(-5 * dy);
        if (position_ok) r += 35 * std::exp(-err) + (angle_ok ? 10 + 5 * is_static : 0);
      }
      *reward = float(r / 100.0);
      return angle_ok && position_ok && is_static;
    }
    double r = std::exp(-5 * d);
    if (d < 0.1) r += 15 * std::exp(-1.5 * err);
    r += angle_ok ? 5 + 2 * is_static : 0;
    *reward = float(r / 60.0);
    return angle_ok && is_static;
  }

 private:
  static std::string Instruction(bool strict, int degrees) {
    return "Rotate the peg by " + std::to_string(degrees) + " degrees to match the target angle" +
           (strict ? " while keeping the center of the peg in place." : ".");
  }
  double TargetDegrees() const { return std::nearbyint(target_ * 180.0 / M_PI); }

  struct ExpertState {
    int stage = 0;
    int hold = 0;
    bool planned = false;
    bool push = false;     // Lenient: turn the peg by pushing one end (PushTurnAction)
    int end = 1;           // the pushed end: +1 / -1 along the peg axis
    Quat hold_quat{1, 0, 0, 0};
    Quat grasp_quat{1, 0, 0, 0};
    Vec3 lift{0, 0, 0};
  };

  bool strict_, posneg_;
  double fixed_target_ = 0;
  double target_ = 0, theta0_ = 0;
  Vec3 peg0_{0, 0, 0};
  ExpertState expert_;
};

// Scripted expert (privileged: peg pose, θ0 and the target), spec §5: top-down grasp at the peg
// centre with the jaw (hand y) across the 5 cm width, i.e. along the peg's y axis.
//   Plan (t = 0): the grasp yaw is one of the two symmetric jaw options; the one that keeps the
//     wrist joint q7 furthest inside its ±2.897 limit after the alignment and the turn.
//   0: open, move over the centre (z 0.10) while turning the jaw into the grasp yaw;
//   1: descend to z 0.03; 2: close (3 steps);
//   3: closed-loop twist: the hand turns by the peg's remaining error (≤ 0.1 rad per step), the
//      TCP held over the start centre, until |error| < 0.02 and the peg is at rest;
//   4: open (3 steps); 5: lift to z 0.10 and hold still.
//   Lenient only: when alignment + turn exceed kTwistBudget (the wrist turns ≤ 0.045 rad per
//     step: drive force limit), PushTurnAction (the spec's alternative) instead.
core::Action RotateTask::ExpertAction() {
  core::Action a{};
  if (done()) return a;
  const TcpPose tcp = Tcp();
  const Vec3 p = ObjectPos(kPeg);
  ExpertState& e = expert_;
  if (!e.planned) {
    const double peg_yaw = QuatYaw(ObjectQuat(kPeg));
    const mjtNum* hx = data()->xmat + 9 * panda().hand_body;
    const double jaw = std::atan2(hx[4], hx[1]);  // hand y axis in xy
    const double align0 = WrapAngle(peg_yaw + M_PI / 2 - jaw);
    // q7 turns by -(world yaw) with the hand pointing down
    const double q7 = data()->qpos[panda().qpos_adr[6]];
    // the shortest alignment (|align| ≤ π/2), unless the turn would push q7 past its limit
    double best = align0 > M_PI / 2 ? align0 - M_PI : align0 < -M_PI / 2 ? align0 + M_PI : align0;
    auto q7_ok = [&](double align) { return std::abs(q7 - (align + target_)) < 2.897 - 0.15; };
    if (!q7_ok(best)) best += best > 0 ? -M_PI : M_PI;
    e.grasp_quat = Compose(best, tcp.quat);
    e.planned = true;
    // Lenient: alignment + twist beyond the wrist's budget -> push one end instead (2× faster)
    if (!strict_ && std::abs(best) + std::abs(target_) > kTwistBudget) {
      e.push = true;
      e.hold_quat = tcp.quat;
      const double yaw = QuatYaw(ObjectQuat(kPeg));
      double best_d = 1e9;
      for (int end : {1, -1}) {  // the end whose push point is nearer the robot (reach)
        const double ex = p[0] + end * kPushRadius * std::cos(yaw);
        const double ey = p[1] + end * kPushRadius * std::sin(yaw);
        const double dist = std::hypot(ex - kBaseX, ey);
        if (dist < best_d) best_d = dist, e.end = end;
      }
    }
  }
  if (e.push) return PushTurnAction();
  Quat want = e.grasp_quat;
  auto xy = [](const Vec3& u, const Vec3& v) { return std::hypot(u[0] - v[0], u[1] - v[1]); };
  const double ang_left = 2 * std::acos(std::min(1.0, std::abs(
      tcp.quat[0] * want[0] + tcp.quat[1] * want[1] + tcp.quat[2] * want[2] +
      tcp.quat[3] * want[3])));
  if (e.stage == 0) {
    a[6] = 1;
    SetPosition(&a, {p[0], p[1], kAboveZ}, tcp.pos, 1.0);
    if (xy(p, tcp.pos) < 0.01 && std::abs(tcp.pos[2] - kAboveZ) < 0.02 && ang_left < 0.25) {
      e.stage = 1;
    }
  } else if (e.stage == 1) {  // descend while the jaw finishes turning
    a[6] = 1;
    SetPosition(&a, {p[0], p[1], kGraspZ}, tcp.pos, 1.0);
    if (tcp.pos[2] < kGraspZ + 0.004 && xy(p, tcp.pos) < 0.006 && ang_left < 0.04) e.stage = 2;
  } else if (e.stage == 2) {
    a[6] = -1;
    SetPosition(&a, {p[0], p[1], kGraspZ}, tcp.pos, 1.0);
    if (++e.hold >= 2) e.stage = 3, e.hold = 0;
  } else if (e.stage == 3) {
    a[6] = -1;
    const double err = AngleError();
    // hold the TCP over the start centre (Strict) or where it is (Lenient)
    const Vec3 hold = strict_ ? Vec3{peg0_[0], peg0_[1], kGraspZ} : Vec3{p[0], p[1], kGraspZ};
    SetPosition(&a, hold, tcp.pos, 1.0, 0.3);
    want = Compose(err, tcp.quat);
    if (std::abs(err) < 0.04 && ArmStatic()) {
      if (++e.hold >= 2) e.stage = 4, e.hold = 0;
    }
  } else if (e.stage == 4) {
    a[6] = 1;
    want = tcp.quat;
    if (++e.hold >= 3) {
      e.stage = 5;
      e.lift = {tcp.pos[0], tcp.pos[1], kAboveZ};
    }
  } else {
    a[6] = 1;
    want = tcp.quat;
    SetPosition(&a, e.lift, tcp.pos, 1.0);
  }
  SetRotation(&a, tcp.quat, want);
  return a;
}

// RotateLenient, when the grasp-and-twist would not fit (alignment + turn > kTwistBudget of
// wrist rotation at ≈ 0.045 rad/step): the closed gripper pushes the peg's side face 2 cm from
// one end, perpendicular to the peg, the way that turns it toward the target (the peg also
// drifts: Lenient allows it). Closed loop on the peg's pose: the push point and direction follow
// the peg; the push depth shrinks with the remaining error; at |error| < kTurnDone the paddle
// backs off and holds still. An overshoot past kTurnRetry restarts from the other side.
//   0: over the pre-push point (3 cm off the face), descend beside the peg; 1: push;
//   2: back off 1.5 cm and hold.
core::Action RotateTask::PushTurnAction() {
  core::Action a{};
  const TcpPose tcp = Tcp();
  const Vec3 c = ObjectPos(kPeg);
  ExpertState& e = expert_;
  a[6] = -1;
  const double yaw = QuatYaw(ObjectQuat(kPeg));
  const double err = AngleError();
  const std::array<double, 2> u{std::cos(yaw), std::sin(yaw)}, n{-u[1], u[0]};
  const double sign = (err >= 0 ? 1.0 : -1.0) * e.end;  // push along sign · n
  const std::array<double, 2> d{sign * n[0], sign * n[1]};
  // the face point pushed (on the -d side of the peg) and the paddle points relative to it
  const double fx = c[0] + e.end * kPushRadius * u[0] - d[0] * kPegHalfWidth;
  const double fy = c[1] + e.end * kPushRadius * u[1] - d[1] * kPegHalfWidth;
  auto off_face = [&](double gap) {
    return Vec3{fx - d[0] * (kPaddleHalf + gap), fy - d[1] * (kPaddleHalf + gap), kPushTurnZ};
  };
  if (e.stage == 0) {
    const Vec3 pre = off_face(0.015);
    SetPosition(&a, FunnelGoal(tcp.pos, pre, 1.5, 0.08), tcp.pos, 1.0);
    if (std::hypot(pre[0] - tcp.pos[0], pre[1] - tcp.pos[1]) < 0.006 &&
        tcp.pos[2] < kPushTurnZ + 0.01) {
      e.stage = 1;
    }
  } else if (e.stage == 1) {
    const double depth = std::clamp(kPushGain * std::abs(err), 0.004, kPushMaxDepth);
    SetPosition(&a, off_face(-depth), tcp.pos, 1.0);
    if (std::abs(err) < kTurnDone) e.stage = 2, e.hold = 0;
  } else {
    if (std::abs(err) > kTurnRetry) {
      e.stage = 0;  // overshot or slipped: start again on the right side
    } else if (e.hold < 3) {
      ++e.hold;
      const Vec3 back = off_face(0.015);
      SetPosition(&a, {back[0], back[1], tcp.pos[2]}, tcp.pos, 1.0, 0.3);
    }
  }
  SetRotation(&a, tcp.quat, e.hold_quat);
  return a;
}

}  // namespace

std::unique_ptr<Task> MakeRotateTask(bool strict, bool posneg, const TaskParams& overrides) {
  return std::make_unique<RotateTask>(strict, posneg, overrides);
}

}  // namespace muvla::sim
