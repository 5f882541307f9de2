#include "sim/tasks/take_it_back/take_it_back.h"

#include <algorithm>
#include <cmath>

#include "core/error.h"
#include "sim/tasks/common/expert_util.h"
#include "sim/tasks/common/shapes.h"
#include "sim/tasks/common/tabletop_task.h"

namespace muvla::sim {

namespace {

constexpr double kHalf = 0.02;         // cube half edge
constexpr double kRingRadius = 0.08;
constexpr double kReachDistance = 0.08;
constexpr double kPushZ = 0.02;        // TCP height while pushing (pad tips 11 mm up)
constexpr double kPadHalf = 0.01;
constexpr double kOverZ = 0.075;       // TCP height with the pad tips (9 mm below) over the cube
constexpr double kGraspBack = 0.008;   // TCP this far behind (-x) the cube centre when grasping
// Gripper action holding the cube: finger target 0.015 m, 5 mm inside its faces (≈ 5 N per
// pad). A hard close (-1, ≈ 30 N) pushes the pads ~1 cm into this light cube's soft contacts
// and squeezes it out.
constexpr float kGripAction = 0.0f;
constexpr float kCloseAction = -0.6f;   // closing (finger target 0): ≈ 20 N at contact
constexpr double kSlideOpening = 0.06;  // finger opening that clears the cube (1 cm a side)
constexpr double kPushBack = kHalf + kPadHalf + 0.005;  // TCP behind the cube centre, pushing
constexpr double kPushLateral = 0.012;  // m, TCP off the cube centre line: re-centre
constexpr double kPushStroke = 0.035;  // m ahead of the paddle commanded per push step
constexpr double kLatchAim = 0.07;     // push to this far short of the goal (latch at 0.08)
constexpr double kLatchBand = 0.015;   // and at most this far beside it (0.074 from the goal)
constexpr double kMinForward = 0.2;    // forward push per unit of sideways drag
constexpr int kHorizon = 60;
constexpr uint64_t kStreamScene = 1;
enum Object { kCube = 0, kStart = 1, kGoal = 2, kChanged = 3 };

using Vec3 = std::array<double, 3>;

class TakeItBackTask final : public TabletopTask {
 public:
  explicit TakeItBackTask(const TaskParams& overrides)
      : TabletopTask("TakeItBack-VLA-v0", "TakeItBack",
                     "Push the cube onto the red target, and when the target changes color, "
                     "return the cube to its original position.",
                     kHorizon, /*success_terminates=*/false, {}, overrides) {
    std::vector<SceneObject> objects;
    SceneObject cube;
    GeomSpec box;
    box.type = "box";
    box.size = {kHalf, kHalf, kHalf};
    cube.geoms = {box};
    cube.rgb = {0, 1, 0};
    objects.push_back(cube);
    const std::array<double, 3> white{1, 1, 1};
    for (const auto& [rgb, group] :
         std::vector<std::pair<std::array<double, 3>, int>>{
             {{0, 0, 1}, 3},
             {{194 / 255.0, 19 / 255.0, 22 / 255.0}, -1},
             {{147 / 255.0, 0, 211 / 255.0}, -1}}) {
      SceneObject ring;
      ring.geoms = RingTarget(kRingRadius, rgb, white, group);
      ring.mocap = true;
      objects.push_back(ring);
    }
    Init(objects);
    Reset(0);
  }

  std::string phase() const override { return switched_ ? "return" : "push"; }
  std::map<std::string, double> episode_info() const override {
    return {{"start_x", start_[0]}, {"start_y", start_[1]}, {"goal_x", goal_[0]},
            {"goal_y", goal_[1]}};
  }
  core::Action ExpertAction() override;

 protected:
  void ResetEpisode(uint64_t seed, int /*forced_cue*/) override {
    core::Rng rng(core::DeriveSeed(seed, kStreamScene));
    const int k = int(rng.UniformInt(-1, 1));
    start_ = {rng.Uniform(-0.05, 0.05), k * 0.1 + rng.Uniform(0, 0.05), 0.001};
    goal_ = {rng.Uniform(0.2, 0.25), rng.Uniform(-0.025, 0.025), 0.001};
    SetFreePose(kCube, {start_[0], start_[1], kHalf});
    SetMocapPose(kStart, start_);
    SetMocapPose(kGoal, goal_);
    SetMocapPose(kChanged, ParkingPosition(kChanged));
    latched_ = switched_ = false;
    expert_ = {};
  }

  void Transition() override {
    if (latched_ && !switched_) {
      switched_ = true;
      SetMocapPose(kGoal, ParkingPosition(kGoal));
      SetMocapPose(kChanged, goal_);
    }
  }

  bool Evaluate(const core::Action& /*applied*/, float* reward) override {
    const auto c = ObjectPos(kCube);
    const double d_goal = std::hypot(c[0] - goal_[0], c[1] - goal_[1]);
    const double d_start = std::hypot(c[0] - start_[0], c[1] - start_[1]);
    if (d_goal < kReachDistance) latched_ = true;
    *reward = float((latched_ ? 10 + 15 * (1 - std::tanh(5 * d_start))
                              : 1.5 * (1 - std::tanh(5 * d_goal))) / 30.0);
    return latched_ && d_start < kReachDistance;
  }

 private:
  struct ExpertState {
    int stage = 0;
    bool have_quat = false;
    std::array<double, 4> quat{1, 0, 0, 0};  // vertical, jaw along world y
  };

  // Closed-loop push of the cube toward `to` with the paddle flat against the cube's -x face
  // (the pads' friction drags the cube sideways, so it barely turns and stays on the face):
  // re-centre behind the face when the TCP is off it by > kPushLateral (over the cube when on
  // the wrong side), otherwise advance ≤ kPushStroke per step along the line from the cube to
  // `to`.
  static void PushToward(core::Action* a, const Vec3& tcp, const Vec3& c, const Vec3& to) {
    const double dx = to[0] - c[0], dy = to[1] - c[1];
    const double d = std::hypot(dx, dy);
    const double n = std::max(1e-6, d);
    const Vec3 behind{c[0] - kPushBack, c[1], kPushZ};
    if (std::abs(tcp[1] - c[1]) > kPushLateral || tcp[0] > behind[0] + 0.008) {
      Vec3 p = behind;
      if (tcp[0] > behind[0] + 0.004) p[2] = kOverZ;  // on the wrong side: go over the cube
      SetPosition(a, p, tcp, 1.0, 0.5);
      return;
    }
    const double adv = std::min(kPushStroke, d);
    SetPosition(a, {behind[0] + dx / n * adv, behind[1] + dy / n * adv, kPushZ}, tcp, 1.0);
  }

  // Where the TCP grasps the cube for the return: kGraspBack behind its centre along the hand x
  // axis (world x), inside the arm's reach; the pads (2 cm wide) still cover its ±y faces.
  static Vec3 GraspPoint(const Vec3& c) { return {c[0] - kGraspBack, c[1], kPushZ}; }
  double FingerOpening() const {
    return data()->qpos[panda().finger_qpos_adr[0]] + data()->qpos[panda().finger_qpos_adr[1]];
  }

  Vec3 start_{0, 0, 0}, goal_{0, 0, 0};
  bool latched_ = false, switched_ = false;
  ExpertState expert_;
};

// Scripted expert (privileged: cube pose, start and goal). The closed gripper is a paddle whose
// 3.2 cm face (normal = hand x) is kept along world x, flush with the cube's -x face (the cube
// starts unrotated), with the jaw (hand y) along world y. No wrist turn is needed.
//   0: funnel to behind the cube (its -x face);
//   1: push it onto the latch disk's near side (7 cm short of the goal in x, ≤ 1.5 cm beside
//      it in y) until the target has switched. The far side of a cube near the goal is beyond
//      this arm's reach, so the cube cannot be pushed back from there; instead:
//   2: back off 1.2 cm and open; 3: slide forward, the open pads passing either side of the
//      cube; 4: close (the pads on its ±y faces); 5: drag it back to the start, holding it
//      with ≈ 5 N per pad; then hold. (The instruction says "return the cube", not how.)
core::Action TakeItBackTask::ExpertAction() {
  core::Action a{};
  if (done()) return a;
  a[6] = -1;
  const TcpPose tcp = Tcp();
  const auto c = ObjectPos(kCube);
  ExpertState& e = expert_;
  if (!e.have_quat) {
    e.quat = JawAlong({0, 1});  // jaw (hand y) along world y
    e.have_quat = true;
  }
  auto dist_xy = [](const Vec3& p, const Vec3& q) { return std::hypot(p[0] - q[0], p[1] - q[1]); };
  if (e.stage == 0) {
    const Vec3 p{c[0] - kPushBack, c[1], kPushZ};
    SetPosition(&a, FunnelGoal(tcp.pos, p, 1.5, 0.08), tcp.pos, 1.0);
    if (dist_xy(p, tcp.pos) < 0.008 && tcp.pos[2] < kPushZ + 0.01) e.stage = 1;
  } else if (e.stage == 1) {
    // the latch disk's near side; stay at the cube's side of the goal line (less sideways drag)
    const double aim_y = goal_[1] + std::clamp(c[1] - goal_[1], -kLatchBand, kLatchBand);
    // the flat face drags the cube sideways only while it also pushes it forward
    const double aim_x =
        std::max(goal_[0] - kLatchAim, c[0] + kMinForward * std::abs(aim_y - c[1]));
    PushToward(&a, tcp.pos, c, {aim_x, aim_y, 0});
    if (switched_) e.stage = 2;
  } else if (e.stage == 2) {  // back off from the cube's face, open
    const Vec3 off{c[0] - kPushBack - 0.012, c[1], kPushZ};
    SetPosition(&a, off, tcp.pos, 1.0, 0.3);
    if (c[0] - tcp.pos[0] > kPushBack + 0.006) a[6] = 1;
    if (FingerOpening() > kSlideOpening) e.stage = 3;
  } else if (e.stage == 3) {  // slide forward: the pads pass either side of the cube
    a[6] = 1;
    const Vec3 g = GraspPoint(c);
    SetPosition(&a, g, tcp.pos, 1.0, 0.5);
    if (dist_xy(g, tcp.pos) < 0.006) e.stage = 4;
  } else if (e.stage == 4) {  // close
    a[6] = kCloseAction;
    if (FingerOpening() < 2 * kHalf + 0.002) e.stage = 5;  // both pads on the cube
  } else {  // drag it back (on the table), then hold
    a[6] = kGripAction;
    if (e.stage == 5) {
      const Vec3 to{tcp.pos[0] + start_[0] - c[0], tcp.pos[1] + start_[1] - c[1], kPushZ};
      SetPosition(&a, to, tcp.pos, 1.0, 0.4);
      if (dist_xy(c, start_) < 0.01) e.stage = 6;
    }
  }
  SetRotation(&a, tcp.quat, e.quat);
  return a;
}

}  // namespace

std::unique_ptr<Task> MakeTakeItBack(const TaskParams& overrides) {
  return std::make_unique<TakeItBackTask>(overrides);
}

}  // namespace muvla::sim
