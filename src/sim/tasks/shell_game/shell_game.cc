#include "sim/tasks/shell_game/shell_game.h"

#include <algorithm>
#include <cmath>

#include "core/error.h"
#include "sim/tasks/common/expert_util.h"
#include "sim/tasks/common/tabletop_task.h"

namespace muvla::sim {

namespace {

// Mug shell at the YCB 025_mug size × MUG_SCALE 1.3 (spec §2), in its upright model frame:
// axis +z, closed bottom at z = -h/2, opening at +h/2, handle on +x.
constexpr double kMugRadius = 0.0605;
constexpr double kMugHalfHeight = 0.0525;
constexpr double kMugWall = 0.006;
constexpr int kMugWallSegments = 12;
constexpr double kHandleOut = 0.025;     // handle bar centre beyond the wall (radial)
constexpr double kHandleHalfZ = 0.03;
constexpr double kBallRadius = 0.02;
constexpr double kBallClearance = 0.0005;  // the held ball floats this high (never in contact)
constexpr double kCupSpacing = 0.2;        // MIN_DIST
constexpr double kSuccessDistance = 0.08;  // 0.05 · 1.6
constexpr double kTouchMaxMugShift = 0.05;
constexpr double kFollowHeight = 0.05;     // the ball follows its cup below this lift
// Push: TCP height. The pads (up to 4.5 cm above the TCP) push the upper wall, and the wrist
// camera's housing (5.2 … 9.2 cm above the TCP, over the mug while pushing) clears the mug's
// closed end (10.5 cm) by 1 cm: the camera never looks at the mug from close up.
constexpr double kPushZ = 0.065;
// Pick: lift of the grasped handle. The goal is 9.25 cm above the resting mug origin and the
// success radius 8 cm; 6 cm (the spec's expert suggests 10) comes to rest sooner within the
// 30 steps (0.98 against 0.94 on the benchmark seeds).
constexpr double kPickLift = 0.06;
constexpr int kHorizon = 30;

enum Stream : uint64_t { kStreamCue = 1, kStreamBall = 2, kStreamLayout = 3 };
enum Object { kCup0 = 0, kBall = 3, kGoal = 4 };

GeomSpec Box(double hx, double hy, double hz, double x, double y, double z, double yaw = 0) {
  GeomSpec g;
  g.type = "box";
  g.size = {hx, hy, hz};
  g.pos = {x, y, z};
  g.quat = YawQuat(yaw);
  return g;
}

std::vector<GeomSpec> MugGeoms() {
  std::vector<GeomSpec> g;
  // wall: boxes around the circle, tangentially overlapping (no see-through seams)
  const double half_width = (kMugRadius - kMugWall) * std::tan(M_PI / kMugWallSegments) + 0.002;
  for (int i = 0; i < kMugWallSegments; ++i) {
    const double a = 2 * M_PI * i / kMugWallSegments;
    const double r = kMugRadius - kMugWall / 2;
    g.push_back(Box(kMugWall / 2, half_width, kMugHalfHeight, r * std::cos(a), r * std::sin(a),
                    0, a));
  }
  GeomSpec bottom;  // the closed end (on top once the mug is upside-down)
  bottom.type = "cylinder";
  bottom.size = {kMugRadius - 0.001, kMugWall / 2, 0};
  bottom.pos = {0, 0, -kMugHalfHeight + kMugWall / 2};
  g.push_back(bottom);
  // handle: an outer bar and two struts, 12 mm thick tangentially (the Pick grasp)
  const double bar_x = kMugRadius + kHandleOut;
  g.push_back(Box(0.005, 0.006, kHandleHalfZ, bar_x, 0, 0));
  for (double z : {-kHandleHalfZ + 0.005, kHandleHalfZ - 0.005}) {
    g.push_back(Box(kHandleOut / 2, 0.006, 0.005, kMugRadius + kHandleOut / 2 - 0.002, 0, z));
  }
  return g;
}

std::array<double, 4> Normalized(std::array<double, 4> q) {
  const double n = std::sqrt(q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3]);
  for (double& v : q) v /= n;
  return q;
}

class ShellGameTask final : public TabletopTask {
 public:
  ShellGameTask(ShellGameMode mode, const TaskParams& overrides)
      : TabletopTask(std::string("ShellGame") + ModeName(mode) + "-VLA-v0", "ShellGame",
                     Instruction(mode), kHorizon, /*success_terminates=*/true,
                     {{"cue_steps", 0}, {"cue_min", 1}, {"cue_max", 5}}, overrides),
        mode_(mode) {
    fixed_cue_ = int(std::lround(Param("cue_steps")));
    cue_min_ = int(std::lround(Param("cue_min")));
    cue_max_ = int(std::lround(Param("cue_max")));
    MUVLA_CHECK(fixed_cue_ >= 0 && 1 <= cue_min_ && cue_min_ <= cue_max_,
                "{}: need cue_steps >= 0 and 1 <= cue_min <= cue_max", spec_.name);
    const int c_max = fixed_cue_ > 0 ? fixed_cue_ : cue_max_;
    MUVLA_CHECK(spec_.horizon > c_max, "{}: horizon {} leaves no free step", spec_.name,
                spec_.horizon);
    mug_quat_ = Normalized(mode == ShellGameMode::kPick ? std::array<double, 4>{0, 1, 2.5, 0}
                                                        : std::array<double, 4>{0, 1, 0.5, 0});
    std::vector<SceneObject> objects;
    for (int k = 0; k < 3; ++k) {
      SceneObject mug;
      mug.geoms = MugGeoms();
      mug.rgb = {0.93, 0.91, 0.86};
      objects.push_back(mug);
    }
    SceneObject ball;
    GeomSpec sphere;
    sphere.type = "sphere";
    sphere.size = {kBallRadius, 0, 0};
    ball.geoms = {sphere};
    ball.rgb = {1, 0, 0};
    objects.push_back(ball);
    SceneObject goal;  // kinematic, visual only, hidden from the sensor cameras
    GeomSpec marker = sphere;
    marker.size = {0.05, 0, 0};
    marker.visual_only = true;
    marker.group = 3;
    goal.geoms = {marker};
    goal.rgb = {0, 1, 0};
    goal.mocap = true;
    objects.push_back(goal);
    Init(objects);
    Reset(0);
  }

  std::string phase() const override { return t_ < cue_steps_ ? "cue" : "act"; }
  std::map<std::string, double> episode_info() const override {
    return {{"cue_steps", cue_steps_}, {"target", target_}, {"num_candidates", 3}};
  }

 protected:
  void ResetEpisode(uint64_t seed, int forced_cue) override {
    core::Rng cue_rng(core::DeriveSeed(seed, kStreamCue));
    const int drawn_c = int(cue_rng.UniformInt(cue_min_, cue_max_));
    cue_steps_ = fixed_cue_ > 0 ? fixed_cue_ : drawn_c;
    core::Rng ball_rng(core::DeriveSeed(seed, kStreamBall));
    const int drawn = int(ball_rng.UniformInt(0, 2));
    target_ = forced_cue >= 0 ? forced_cue % 3 : drawn;
    core::Rng layout_rng(core::DeriveSeed(seed, kStreamLayout));
    const double cx = layout_rng.Uniform(-0.1, 0.1), cy = layout_rng.Uniform(-0.1, 0.1);
    for (int k = 0; k < 3; ++k) {
      cup_pos_[k] = {cx, cy + kCupSpacing * (k - 1), kMugHalfHeight};
      mug_frozen_[k] = true;
    }
    ball0_ = {cup_pos_[target_][0], cup_pos_[target_][1], kBallRadius};
    ball_held_ = true;
    goal_ = ball0_;
    if (mode_ == ShellGameMode::kPush) goal_ = {ball0_[0] + 0.10, ball0_[1], ball0_[2] + 0.025};
    if (mode_ == ShellGameMode::kPick) goal_[2] += 0.125;
    if (mode_ == ShellGameMode::kTouch) {
      SetMocapPose(kGoal, ParkingPosition(kGoal));
    } else {
      SetMocapPose(kGoal, goal_);
    }
    expert_ = {};
    max_shift_ = 0;
    Hold();
  }

  bool ActionsFrozen() const override { return t_ < cue_steps_; }
  void AfterSubstep() override { Hold(); }
  // the ball is under its cup from the reveal until the cup is lifted off it
  bool ObjectHidden(int k) const override {
    return k == kBall && ball_held_ && !mug_frozen_[target_];
  }

  void Transition() override {
    if (t_ == cue_steps_) {  // reveal the mugs in place with zero velocity
      for (int k = 0; k < 3; ++k) {
        mug_frozen_[k] = false;
        SetFreePose(k, cup_pos_[k], mug_quat_);
      }
    }
    Hold();
  }

  bool Evaluate(const core::Action& applied, float* reward) override {
    *reward = 0;
    if (t_ < cue_steps_) return false;
    const auto cup = ObjectPos(target_);
    const bool is_static = ArmStatic();
    const TcpPose tcp = Tcp();
    const double d_tcp = Dist(cup, tcp.pos);
    if (mode_ == ShellGameMode::kTouch) {
      for (int k = 0; k < 3; ++k) {
        const auto p = ObjectPos(k);
        max_shift_ = std::max(max_shift_, std::hypot(p[0] - cup_pos_[k][0], p[1] - cup_pos_[k][1]));
      }
      const bool placed = d_tcp <= kSuccessDistance;
      *reward = float(((1 - std::tanh(5 * d_tcp)) + 2.0 * (is_static && placed) -
                       0.1 * std::tanh(10 * max_shift_)) / 3.0);
      return placed && is_static && max_shift_ <= kTouchMaxMugShift;
    }
    const double d_goal = Dist(goal_, cup);
    const bool placed = d_goal <= kSuccessDistance;
    if (mode_ == ShellGameMode::kPush) {
      *reward = float(((1 - std::tanh(10 * d_tcp)) +
                       2 * (1 - std::tanh(5 * d_goal)) * (d_tcp <= 0.08) +
                       0.4 * (is_static && placed)) / 4.0);
    } else {
      const double d_handle = Dist(HandlePoint(target_), tcp.pos);
      *reward = float((3 * (1 - std::tanh(10 * d_handle)) + 2.0 * (d_handle <= 0.04) +
                       10 * (1 - std::tanh(5 * d_goal)) * (d_handle <= 0.04)) / 75.0);
    }
    (void)applied;
    return placed && is_static;
  }

 public:
  core::Action ExpertAction() override;

 private:
  static const char* ModeName(ShellGameMode m) {
    return m == ShellGameMode::kTouch ? "Touch" : m == ShellGameMode::kPush ? "Push" : "Pick";
  }
  static std::string Instruction(ShellGameMode m) {
    switch (m) {
      case ShellGameMode::kTouch:
        return "Observe which cup hides the ball, wait, then touch that cup.";
      case ShellGameMode::kPush:
        return "Observe which cup hides the ball, wait, then push that cup forward.";
      case ShellGameMode::kPick:
        break;
    }
    return "Observe which cup hides the ball, wait, then pick up that cup and lift it.";
  }
  static double Dist(const std::array<double, 3>& a, const std::array<double, 3>& b) {
    return std::sqrt((a[0] - b[0]) * (a[0] - b[0]) + (a[1] - b[1]) * (a[1] - b[1]) +
                     (a[2] - b[2]) * (a[2] - b[2]));
  }

  // World position of the middle of cup k's handle bar.
  std::array<double, 3> HandlePoint(int k) const {
    const mjtNum local[3] = {kMugRadius + kHandleOut, 0, 0};
    const auto q = ObjectQuat(k);
    mjtNum w[3];
    mju_rotVecQuat(w, local, q.data());
    const auto p = ObjectPos(k);
    return {p[0] + w[0], p[1] + w[1], p[2] + w[2]};
  }

  // Kinematic holds: parked mugs during the cue; the ball at its cup's xy while the cup rests.
  void Hold() {
    for (int k = 0; k < 3; ++k) {
      if (mug_frozen_[k]) SetFreePose(k, ParkingPosition(k));
    }
    if (!ball_held_) return;
    std::array<double, 3> p = ball0_;
    if (!mug_frozen_[target_]) {
      const mjData* d = data();
      const mjtNum* q = d->qpos + object(target_).qpos_adr;  // current (post-substep) pose
      if (q[2] - kMugHalfHeight > kFollowHeight) {
        ball_held_ = false;  // lifted: the ball stays on the table as a free body
        SetFreePose(kBall, {p[0], p[1], kBallRadius + kBallClearance});
        return;
      }
      p = {q[0], q[1], kBallRadius};
    }
    SetFreePose(kBall, {p[0], p[1], p[2] + kBallClearance});
  }

  struct ExpertState {
    int stage = 0;
    int hold = 0;
    bool have_ref = false;
    std::array<double, 4> ref_quat{1, 0, 0, 0};
    std::array<double, 3> push_start{0, 0, 0};
  };

  ShellGameMode mode_;
  std::array<double, 4> mug_quat_{1, 0, 0, 0};
  int fixed_cue_ = 0, cue_min_ = 1, cue_max_ = 5;
  // episode state
  int cue_steps_ = 1, target_ = 0;
  std::array<std::array<double, 3>, 3> cup_pos_{};
  std::array<bool, 3> mug_frozen_{true, true, true};
  std::array<double, 3> ball0_{0, 0, 0}, goal_{0, 0, 0};
  bool ball_held_ = true;
  double max_shift_ = 0;
  ExpertState expert_;
};

// Scripted expert (privileged: reads cup k and its handle from the simulator).
//   Touch: funnel move to 0.068 m above cup k's origin (pad tips 7 mm above the mug), hold.
//   Push:  closed gripper; funnel move to (cup - 0.095 x, z kPushZ), then push +x by 0.10 at
//          ≤ 5 cm per step, then hold still.
//   Pick:  open; turn the jaw across the handle bar while moving to it (TCP z 0.07), close
//          for 2 steps, lift kPickLift, hold.
core::Action ShellGameTask::ExpertAction() {
  core::Action a{};
  if (done() || t_ <= cue_steps_) return a;  // frozen phase plus one buffer step
  const TcpPose tcp = Tcp();
  ExpertState& e = expert_;
  if (!e.have_ref) {
    e.ref_quat = tcp.quat;
    e.have_ref = true;
  }
  const auto cup = ObjectPos(target_);
  std::array<double, 4> want_quat = e.ref_quat;
  if (mode_ == ShellGameMode::kTouch) {
    const std::array<double, 3> goal{cup[0], cup[1], cup[2] + 0.068};
    SetPosition(&a, FunnelGoal(tcp.pos, goal, 1.5, 0.10), tcp.pos, 1.0);
    a[6] = 0;
  } else if (mode_ == ShellGameMode::kPush) {
    a[6] = -1;
    const std::array<double, 3> pre{cup[0] - kMugRadius - 0.035, cup[1], kPushZ};
    if (e.stage == 0) {
      SetPosition(&a, FunnelGoal(tcp.pos, pre, 1.5, 0.12), tcp.pos, 1.0);
      if (Dist(pre, tcp.pos) < 0.012) {
        e.stage = 1;
        e.push_start = tcp.pos;
      }
    }
    if (e.stage == 1) {
      const std::array<double, 3> end{e.push_start[0] + 0.10, e.push_start[1], kPushZ};
      SetPosition(&a, end, tcp.pos, 1.0, 0.5);
      if (std::abs(end[0] - tcp.pos[0]) < 0.005) e.stage = 2;
    }
    if (e.stage == 2) {
      for (int i = 0; i < 3; ++i) a[i] = 0;
    }
  } else {  // Pick
    const auto handle = HandlePoint(target_);
    // jaw (hand y) across the bar: perpendicular to the handle's radial direction
    const double radial = std::atan2(handle[1] - cup[1], handle[0] - cup[0]);
    const mjtNum* hx = data()->xmat + 9 * panda().hand_body;
    const double jaw = std::atan2(hx[4], hx[1]);  // hand y axis (xmat column 1) in xy
    double err = WrapAngle(radial + M_PI / 2 - jaw);
    if (err > M_PI / 2) err -= M_PI;
    if (err < -M_PI / 2) err += M_PI;
    if (e.stage == 0) {
      const mjtNum zaxis[3] = {0, 0, 1};
      mjtNum rz[4], q[4];
      mju_axisAngle2Quat(rz, zaxis, err);
      mju_mulQuat(q, rz, tcp.quat.data());
      e.ref_quat = {q[0], q[1], q[2], q[3]};
      const std::array<double, 3> goal{handle[0], handle[1], 0.07};
      SetPosition(&a, FunnelGoal(tcp.pos, goal, 1.5, 0.12), tcp.pos, 1.0);
      a[6] = 1;
      if (Dist(goal, tcp.pos) < 0.01 && std::abs(err) < 0.15) e.stage = 1;
      want_quat = e.ref_quat;
    } else if (e.stage == 1) {
      a[6] = -1;
      if (++e.hold >= 2) {
        e.stage = 2;
        e.push_start = tcp.pos;
      }
    } else {
      a[6] = -1;
      const std::array<double, 3> up{e.push_start[0], e.push_start[1],
                                     e.push_start[2] + kPickLift};
      SetPosition(&a, up, tcp.pos, 1.0);
    }
  }
  SetRotation(&a, tcp.quat, want_quat);
  return a;
}

}  // namespace

std::unique_ptr<Task> MakeShellGameTask(ShellGameMode mode, const TaskParams& overrides) {
  return std::make_unique<ShellGameTask>(mode, overrides);
}

}  // namespace muvla::sim
