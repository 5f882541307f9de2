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
    std::array<double, 4> quat{1, 0, 0, 0};
  };

  // Closed-loop push of the cube toward `to`: re-aims the paddle behind the cube's current
  // centre on the line to `to` (lateral error > 1.5 cm: move there first), then advances ≤ 3.5 cm
  // per step along that line.
  static void PushToward(core::Action* a, const Vec3& tcp, const Vec3& c, const Vec3& to) {
    const double dx = to[0] - c[0], dy = to[1] - c[1];
    const double d = std::hypot(dx, dy);
    const double n = std::max(1e-6, d);
    const double ux = dx / n, uy = dy / n;
    const double back = kHalf + kPadHalf + 0.005;
    const Vec3 behind{c[0] - ux * back, c[1] - uy * back, kPushZ};
    const double rx = tcp[0] - c[0], ry = tcp[1] - c[1];
    const double lateral = std::abs(rx * uy - ry * ux);
    const double along = rx * ux + ry * uy;  // negative: behind the cube
    if (lateral > 0.015 || along > -back + 0.01 + 0.004) {
      Vec3 p = behind;
      if (along > -back + 0.004) p[2] = 0.07;  // on the wrong side: go over the cube
      SetPosition(a, p, tcp, 1.0, 0.5);
      return;
    }
    const double adv = std::min(0.035, d);
    SetPosition(a, {behind[0] + ux * adv, behind[1] + uy * adv, kPushZ}, tcp, 1.0);
  }

  Vec3 start_{0, 0, 0}, goal_{0, 0, 0};
  bool latched_ = false, switched_ = false;
  ExpertState expert_;
};

// Scripted expert (privileged: cube pose, start and goal). The closed gripper is a paddle whose
// 3.2 cm face (normal = hand x) is turned perpendicular to the start→goal line (≤ π/2 of
// yaw; the face is symmetric under a half turn, so the same yaw serves the return push).
//   0: funnel to behind the cube (cube - dir · 0.035, z 0.02);
//   1: push the cube to 5.5 cm short of the goal (inside the 8 cm latch radius; the far side of
//      a cube on the goal centre is out of the arm's reach), until the target has switched
//      (≤ 3 cm per step: the cube slides on);
//   2: lift to z 0.09 and pass to the far side (cube + dir' · 0.035, dir' from start to cube);
//   3: descend; 4: push back until the cube is 1.5 cm from the start (or the paddle is at its
//      end point); 5: hold.
core::Action TakeItBackTask::ExpertAction() {
  core::Action a{};
  if (done()) return a;
  a[6] = -1;
  const TcpPose tcp = Tcp();
  const auto c = ObjectPos(kCube);
  ExpertState& e = expert_;
  const double lx = goal_[0] - start_[0], ly = goal_[1] - start_[1];
  const double ln = std::hypot(lx, ly);
  const std::array<double, 2> dir{lx / ln, ly / ln};
  if (!e.have_quat) {
    const mjtNum* hx = data()->xmat + 9 * panda().hand_body;
    // jaw (hand y) perpendicular to dir
    double err = WrapAngle(std::atan2(dir[1], dir[0]) + M_PI / 2 - std::atan2(hx[4], hx[1]));
    if (err > M_PI / 2) err -= M_PI;
    if (err < -M_PI / 2) err += M_PI;
    const mjtNum zaxis[3] = {0, 0, 1};
    mjtNum rz[4], q[4];
    mju_axisAngle2Quat(rz, zaxis, err);
    mju_mulQuat(q, rz, tcp.quat.data());
    e.quat = {q[0], q[1], q[2], q[3]};
    e.have_quat = true;
  }
  const double back = kHalf + kPadHalf + 0.005;
  auto dist_xy = [](const Vec3& p, const Vec3& q) { return std::hypot(p[0] - q[0], p[1] - q[1]); };
  // push line through the cube toward `to`
  auto behind = [&](const Vec3& to, double z) {
    const double dx = to[0] - c[0], dy = to[1] - c[1];
    const double n = std::max(1e-6, std::hypot(dx, dy));
    return Vec3{c[0] - dx / n * back, c[1] - dy / n * back, z};
  };
  if (e.stage == 0) {
    const Vec3 p = behind(goal_, kPushZ);
    SetPosition(&a, FunnelGoal(tcp.pos, p, 1.5, 0.08), tcp.pos, 1.0);
    if (dist_xy(p, tcp.pos) < 0.008 && tcp.pos[2] < kPushZ + 0.01) e.stage = 1;
  } else if (e.stage == 1) {
    const Vec3 aim{goal_[0] - dir[0] * 0.055, goal_[1] - dir[1] * 0.055, 0};
    PushToward(&a, tcp.pos, c, aim);
    if (switched_) e.stage = 2;
  } else if (e.stage == 2 || e.stage == 3) {
    const Vec3 p = behind(start_, e.stage == 2 ? 0.09 : kPushZ);
    SetPosition(&a, p, tcp.pos, 1.0);
    if (e.stage == 2 && dist_xy(p, tcp.pos) < 0.01) e.stage = 3;
    if (e.stage == 3 && tcp.pos[2] < kPushZ + 0.01) e.stage = 4;
    if (e.stage == 2 && tcp.pos[2] < 0.07) {  // rise first, then cross over
      a[0] = a[1] = 0;
    }
  } else if (e.stage == 4) {
    PushToward(&a, tcp.pos, c, start_);
    if (dist_xy(c, start_) < 0.015) e.stage = 5;
  }
  SetRotation(&a, tcp.quat, e.quat);
  return a;
}

}  // namespace

std::unique_ptr<Task> MakeTakeItBack(const TaskParams& overrides) {
  return std::make_unique<TakeItBackTask>(overrides);
}

}  // namespace muvla::sim
