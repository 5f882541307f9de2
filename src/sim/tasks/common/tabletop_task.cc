#include "sim/tasks/common/tabletop_task.h"

#include <algorithm>
#include <chrono>
#include <cmath>

#include "core/error.h"

namespace muvla::sim {

namespace {

constexpr int kSubsteps = 5;  // 100 Hz physics per 20 Hz control step
constexpr int kImageSize = 128;
constexpr uint64_t kStreamArm = 0;

double Seconds(std::chrono::steady_clock::time_point start) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
}

}  // namespace

std::array<double, 4> YawQuat(double yaw) {
  return {std::cos(yaw / 2), 0, 0, std::sin(yaw / 2)};
}

std::array<double, 4> TurnedAboutZ(const std::array<double, 4>& q, double angle) {
  const mjtNum zaxis[3] = {0, 0, 1};
  mjtNum rz[4], out[4];
  mju_axisAngle2Quat(rz, zaxis, angle);
  mju_mulQuat(out, rz, q.data());
  return {out[0], out[1], out[2], out[3]};
}

double QuatYaw(const std::array<double, 4>& q) {
  // XYZ (static) Euler: R = Rz(c) Ry(b) Rx(a); c = atan2(R10, R00).
  const double w = q[0], x = q[1], y = q[2], z = q[3];
  return std::atan2(2 * (w * z + x * y), 1 - 2 * (y * y + z * z));
}

double WrapAngle(double a) {
  a = std::fmod(a + M_PI, 2 * M_PI);
  if (a <= 0) a += 2 * M_PI;
  return a - M_PI;
}

float ClipUnit(double v) { return float(std::min(1.0, std::max(-1.0, v))); }

TabletopTask::TabletopTask(std::string name, std::string family, std::string instruction,
                           int default_horizon, bool success_terminates, TaskParams defaults,
                           const TaskParams& overrides)
    : instruction_(std::move(instruction)) {
  defaults.emplace("render", 1);
  defaults.emplace("horizon", 0);
  for (const auto& [key, value] : overrides) {
    if (!defaults.count(key)) {
      std::string known;
      for (const auto& [k, v] : defaults) known += (known.empty() ? "" : ", ") + k;
      MUVLA_FAIL("{}: unknown task parameter '{}' (known: {})", name, key, known);
    }
    MUVLA_CHECK(std::isfinite(value), "{}: parameter '{}' is not finite", name, key);
    defaults[key] = value;
  }
  int horizon = int(std::lround(defaults["horizon"]));
  if (horizon <= 0) horizon = default_horizon;
  defaults["horizon"] = horizon;
  render_ = std::lround(defaults["render"]) != 0;
  spec_.name = std::move(name);
  spec_.family = std::move(family);
  spec_.horizon = horizon;
  spec_.instruction = instruction_;
  spec_.image_size = kImageSize;
  spec_.success_terminates = success_terminates;
  if (!render_) spec_.cameras.clear();
  spec_.params = std::move(defaults);
}

void TabletopTask::Init(const std::vector<SceneObject>& objects) {
  model_ = CompileModel(BuildTabletopXml(objects));
  const mjModel* m = model_.get();
  data_.reset(mj_makeData(m));
  scratch_.reset(mj_makeData(m));
  MUVLA_CHECK(data_ && scratch_, "{}: mj_makeData failed", spec_.name);
  panda_ = PandaIds::FromModel(m);
  for (size_t k = 0; k < objects.size(); ++k) {
    const std::string name = "obj" + std::to_string(k);
    ObjectIds ids;
    ids.body = mj_name2id(m, mjOBJ_BODY, name.c_str());
    MUVLA_CHECK(ids.body >= 0, "{}: model lacks body {}", spec_.name, name);
    if (objects[k].mocap) {
      ids.mocap = m->body_mocapid[ids.body];
    } else {
      const int joint = m->body_jntadr[ids.body];
      ids.qpos_adr = m->jnt_qposadr[joint];
      ids.dof_adr = m->jnt_dofadr[joint];
    }
    objects_.push_back(ids);
    rendered_.push_back(BodyRendered(m, ids.body));
  }
  const int fingers[2] = {mj_name2id(m, mjOBJ_BODY, "left_finger"),
                          mj_name2id(m, mjOBJ_BODY, "right_finger")};
  for (int g = 0; g < m->ngeom; ++g) {
    for (int f = 0; f < 2; ++f) {
      if (m->geom_bodyid[g] == fingers[f]) pad_geom_[f] = g;
    }
  }
  MUVLA_CHECK(pad_geom_[0] >= 0 && pad_geom_[1] >= 0, "{}: finger pads not found", spec_.name);
  if (render_) renderer_ = std::make_unique<Renderer>(m, kImageSize, kImageSize);
}

core::Observation TabletopTask::Reset(uint64_t seed) { return ResetImpl(seed, -1); }

core::Observation TabletopTask::ResetCounterfactual(uint64_t seed, int cue_variant) {
  return ResetImpl(seed, std::max(0, cue_variant));
}

core::Observation TabletopTask::ResetImpl(uint64_t seed, int forced_cue) {
  MUVLA_CHECK(model_ != nullptr, "{}: Init() was not called", spec_.name);
  const mjModel* m = model_.get();
  mjData* d = data_.get();
  mj_resetData(m, d);  // every object at its parking pose
  t_ = 0;
  terminated_ = false;
  success_once_ = false;
  core::Rng arm_rng(core::DeriveSeed(seed, kStreamArm));
  ResetPanda(m, d, panda_, &arm_rng);
  ResetEpisode(seed, forced_cue);
  mj_forward(m, d);
  return Observe();
}

StepResult TabletopTask::Step(const core::Action& action) {
  for (int i = 0; i < core::kActionDim; ++i) {
    MUVLA_CHECK(std::isfinite(action[i]), "{}: action[{}] is {} (actions must be finite; "
                "components are clipped to [-1, 1])", spec_.name, i, action[i]);
  }
  MUVLA_CHECK(!done(), "{}: Step() after the episode ended at t = {}; call Reset()", spec_.name,
              t_);
  const auto start = std::chrono::steady_clock::now();
  const mjModel* m = model_.get();
  mjData* d = data_.get();
  core::Action applied{};
  if (!ActionsFrozen()) {
    for (int i = 0; i < core::kActionDim; ++i) applied[i] = ClipUnit(action[i]);
  }
  JointTargets targets;
  ApplyEeDeltaPose(m, d, scratch_.get(), panda_, applied, &targets);
  for (int s = 0; s < kSubsteps; ++s) {
    StepWithDrives(m, d, panda_, targets);
    AfterSubstep();
  }
  ++t_;
  Transition();
  mj_forward(m, d);

  StepResult result;
  result.success = Evaluate(applied, &result.reward);
  if (result.success) result.reward = 1.0f;
  success_once_ = success_once_ || result.success;
  result.terminated = result.success && spec_.success_terminates;
  terminated_ = result.terminated;
  result.truncated = !result.terminated && t_ >= spec_.horizon;
  physics_s_ += Seconds(start);
  result.observation = Observe();
  return result;
}

core::Observation TabletopTask::Observe() {
  core::Observation obs;
  obs.proprio = ReadProprio(model_.get(), data_.get(), panda_);
  obs.instruction = instruction_;
  obs.step = t_;
  obs.phase = phase();
  if (render_) {
    const auto start = std::chrono::steady_clock::now();
    obs.cameras.resize(2);
    obs.cameras[0].first = "base";
    obs.cameras[1].first = "wrist";
    renderer_->RenderCameras(model_.get(), data_.get(), {panda_.base_camera, panda_.wrist_camera},
                             {&obs.cameras[0].second, &obs.cameras[1].second});
    obs.camera_poses = {ReadCameraPose(model_.get(), data_.get(), panda_.base_camera),
                        ReadCameraPose(model_.get(), data_.get(), panda_.wrist_camera)};
    render_s_ += Seconds(start);
  }
  return obs;
}

std::array<double, 3> TabletopTask::ObjectPos(int k) const {
  const mjtNum* p = data_->xpos + 3 * objects_.at(size_t(k)).body;
  return {p[0], p[1], p[2]};
}

std::vector<ObjectPlace> TabletopTask::ObjectPlaces() const {
  std::vector<ObjectPlace> places(objects_.size());
  for (size_t k = 0; k < objects_.size(); ++k) {
    places[k].pos = ObjectPos(int(k));
    places[k].visible = rendered_[k] && !IsParked(places[k].pos) && !ObjectHidden(int(k));
  }
  return places;
}

std::array<double, 4> TabletopTask::ObjectQuat(int k) const {
  const mjtNum* q = data_->xquat + 4 * objects_.at(size_t(k)).body;
  return {q[0], q[1], q[2], q[3]};
}

std::array<double, 3> TabletopTask::ObjectLinVel(int k) const {
  const ObjectIds& o = objects_.at(size_t(k));
  if (o.dof_adr < 0) return {0, 0, 0};
  const mjtNum* v = data_->qvel + o.dof_adr;  // freejoint: linear velocity in the world frame
  return {v[0], v[1], v[2]};
}

void TabletopTask::SetFreePose(int k, const std::array<double, 3>& pos,
                               const std::array<double, 4>& quat,
                               const std::array<double, 3>& linvel,
                               const std::array<double, 3>& angvel) {
  const ObjectIds& o = objects_.at(size_t(k));
  MUVLA_CHECK(o.qpos_adr >= 0, "{}: object {} is not a free body", spec_.name, k);
  mjData* d = data_.get();
  mjtNum* q = d->qpos + o.qpos_adr;
  for (int i = 0; i < 3; ++i) q[i] = pos[i];
  for (int i = 0; i < 4; ++i) q[3 + i] = quat[i];
  mju_normalize4(q + 3);
  mjtNum* v = d->qvel + o.dof_adr;
  // freejoint angular velocity is in the body frame: rotate the world-frame vector into it
  mjtNum local[3], neg[4];
  mju_negQuat(neg, q + 3);
  mju_rotVecQuat(local, angvel.data(), neg);
  for (int i = 0; i < 3; ++i) {
    v[i] = linvel[i];
    v[3 + i] = local[i];
  }
}

void TabletopTask::SetMocapPose(int k, const std::array<double, 3>& pos,
                                const std::array<double, 4>& quat) {
  const ObjectIds& o = objects_.at(size_t(k));
  MUVLA_CHECK(o.mocap >= 0, "{}: object {} is not a mocap body", spec_.name, k);
  mjData* d = data_.get();
  for (int i = 0; i < 3; ++i) d->mocap_pos[3 * o.mocap + i] = pos[i];
  for (int i = 0; i < 4; ++i) d->mocap_quat[4 * o.mocap + i] = quat[i];
}

std::array<double, 4> TabletopTask::JawAlong(const std::array<double, 2>& dir) const {
  const mjtNum* hx = data_->xmat + 9 * panda_.hand_body;  // hand y axis: xmat column 1
  double err = WrapAngle(std::atan2(dir[1], dir[0]) - std::atan2(hx[4], hx[1]));
  if (err > M_PI / 2) err -= M_PI;
  if (err < -M_PI / 2) err += M_PI;
  return TurnedAboutZ(Tcp().quat, err);
}

bool TabletopTask::IsGrasping(int body, double min_force) const {
  const mjModel* m = model_.get();
  const mjData* d = data_.get();
  std::array<double, 2> force{0, 0};
  for (int i = 0; i < d->ncon; ++i) {
    const mjContact& c = d->contact[i];
    for (int f = 0; f < 2; ++f) {
      const bool pad1 = c.geom1 == pad_geom_[f] && m->geom_bodyid[c.geom2] == body;
      const bool pad2 = c.geom2 == pad_geom_[f] && m->geom_bodyid[c.geom1] == body;
      if (!pad1 && !pad2) continue;
      mjtNum wrench[6];
      mj_contactForce(m, d, i, wrench);
      force[f] += std::abs(wrench[0]);  // normal component (contact frame)
    }
  }
  return force[0] >= min_force && force[1] >= min_force;
}

int TabletopTask::mujoco_warnings() const {
  int count = 0;
  for (int i = 0; i < mjNWARNING; ++i) count += data_->warning[i].number;
  return count;
}

}  // namespace muvla::sim
