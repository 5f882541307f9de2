#include "sim/tasks/common/cue_recall.h"

#include <algorithm>
#include <cctype>
#include <chrono>
#include <cmath>
#include <limits>

#include "core/error.h"

namespace muvla::sim {

namespace {

constexpr int kSubsteps = 5;              // 100 Hz physics per 20 Hz control step
constexpr double kObjectZ = 0.02;         // object centres rest at z = 0.02
constexpr double kSuccessDistance = 0.05; // m
// The expert's final TCP height above the target centre (task parameter expert_hover). Spec §7
// descends to +0.03 / 0.02 / 0.015; muvla used 0.04 until session 16, which left a policy only
// 3 cm of horizontal error inside the success sphere (docs/RESULTS.md, session 16).
constexpr double kDefaultExpertHover = 0.02;
constexpr double kCueClearance = 0.0005;  // the held cue object floats this high
constexpr int kDefaultHorizon = 25;
constexpr int kMinFreeSteps = 15;         // 25 - 5 - 5
constexpr int kImageSize = 128;

enum Stream : uint64_t { kStreamArm = 0, kStreamPhases = 1, kStreamTarget = 2, kStreamLayout = 3 };

using Vec2 = std::array<double, 2>;

double MinSpacing(const std::vector<Vec2>& p) {
  double best = 1e9;
  for (size_t i = 0; i < p.size(); ++i)
    for (size_t j = i + 1; j < p.size(); ++j)
      best = std::min(best, std::hypot(p[i][0] - p[j][0], p[i][1] - p[j][1]));
  return best;
}

std::vector<Vec2> Jittered(const std::vector<Vec2>& p, double sigma, core::Rng* rng) {
  std::vector<Vec2> out = p;
  for (Vec2& v : out) {
    v[0] += rng->Normal(0, sigma);
    v[1] += rng->Normal(0, sigma);
  }
  return out;
}

// Resample (≤ tries) until the minimum spacing reaches `spacing`; keeps the last draw.
std::vector<Vec2> JitterUntil(const std::vector<Vec2>& nominal, double sigma, double spacing,
                              int tries, core::Rng* rng) {
  std::vector<Vec2> p;
  for (int i = 0; i < tries; ++i) {
    p = Jittered(nominal, sigma, rng);
    if (MinSpacing(p) >= spacing) break;
  }
  return p;
}

// Best of `tries` draws by minimum spacing, stopping early once `spacing` is reached.
std::vector<Vec2> JitterBest(const std::vector<Vec2>& nominal, double sigma, double spacing,
                             int tries, core::Rng* rng) {
  std::vector<Vec2> best;
  double best_spacing = -1;
  for (int i = 0; i < tries; ++i) {
    std::vector<Vec2> p = Jittered(nominal, sigma, rng);
    const double s = MinSpacing(p);
    if (s > best_spacing) {
      best = p;
      best_spacing = s;
    }
    if (best_spacing >= spacing) break;
  }
  return best;
}

std::vector<Vec2> NominalLayout(CueRecallLayout layout, int n) {
  std::vector<Vec2> p;
  if (layout == CueRecallLayout::kLineSpread) {
    for (int k = 0; k < n; ++k) p.push_back({0.0, 0.1 * ((n - 1) / 2.0 - k)});
    return p;
  }
  for (int k = 0; k < n; ++k) {
    const int j = k - n / 2;
    double angle, shift;
    if (layout == CueRecallLayout::kArc) {
      angle = M_PI * j / n;
      shift = 0.025 * j;
    } else {  // kArcPaired
      angle = (n % 2 == 0) ? M_PI * (k + 0.5 - n / 2.0) / n : M_PI * j / double(n);
      shift = (n == 9) ? 0.025 * j : 0.0;
    }
    p.push_back({-0.25 + 0.3 * std::cos(angle), 0.3 * std::sin(angle) - shift});
  }
  return p;
}

int Param(const TaskParams& p, const char* key) { return int(std::lround(p.at(key))); }

// The variant's instruction with its last words naming object `target` (name_target = 1).
std::string NamingInstruction(const CueRecallVariant& variant, int target) {
  const CueRecallObject& o = variant.objects[size_t(target)];
  std::string colour = o.colour.name;
  std::transform(colour.begin(), colour.end(), colour.begin(),
                 [](unsigned char c) { return char(std::tolower(c)); });
  std::string shape = ShapeName(o.shape);
  std::replace(shape.begin(), shape.end(), '_', '-');
  const size_t at = variant.instruction.rfind(" touch the ");
  MUVLA_CHECK(at != std::string::npos, "{}: instruction '{}' has no ' touch the ' to name the "
              "target after (name_target)", variant.name, variant.instruction);
  return variant.instruction.substr(0, at) + " touch the " + colour + " " + shape + ".";
}

}  // namespace

CueRecallTask::CueRecallTask(CueRecallVariant variant, const TaskParams& overrides)
    : variant_(std::move(variant)) {
  const int n = int(variant_.objects.size());
  MUVLA_CHECK(n >= 2, "{}: needs at least 2 objects, got {}", variant_.name, n);

  // --- parameters: defaults, then overrides (unknown names are an error)
  TaskParams params = {{"cue_steps", 0},  {"empty_steps", 0}, {"cue_min", 1},   {"cue_max", 5},
                       {"empty_min", 1},  {"empty_max", 5},   {"horizon", 0},   {"render", 1},
                       {"expert_hover", kDefaultExpertHover}, {"name_target", 0}};
  for (const auto& [key, value] : overrides) {
    if (key == "num_candidates" || key == "palette" || key == "ood_colours")
      continue;  // consumed by the family
    MUVLA_CHECK(params.count(key), "{}: unknown task parameter '{}' (known: cue_steps, "
                "empty_steps, cue_min, cue_max, empty_min, empty_max, horizon, render, "
                "expert_hover, name_target, num_candidates, palette, ood_colours)",
                variant_.name, key);
    MUVLA_CHECK(std::isfinite(value), "{}: parameter '{}' is not finite", variant_.name, key);
    params[key] = value;
  }
  fixed_cue_ = Param(params, "cue_steps");
  fixed_empty_ = Param(params, "empty_steps");
  cue_min_ = Param(params, "cue_min");
  cue_max_ = Param(params, "cue_max");
  empty_min_ = Param(params, "empty_min");
  empty_max_ = Param(params, "empty_max");
  render_ = Param(params, "render") != 0;
  name_target_ = Param(params, "name_target");
  MUVLA_CHECK(name_target_ == 0 || name_target_ == 1, "{}: name_target must be 0 or 1, got {}",
              variant_.name, name_target_);
  expert_hover_ = params.at("expert_hover");
  MUVLA_CHECK(expert_hover_ >= 0.01 && expert_hover_ <= 0.045,
              "{}: expert_hover {} m is outside [0.01, 0.045] (below, the fingers press into the "
              "objects; above, the expert's final TCP is outside the 0.05 m success sphere)",
              variant_.name, expert_hover_);
  MUVLA_CHECK(fixed_cue_ >= 0 && fixed_empty_ >= 0, "{}: cue_steps/empty_steps must be >= 0",
              variant_.name);
  MUVLA_CHECK(1 <= cue_min_ && cue_min_ <= cue_max_, "{}: need 1 <= cue_min <= cue_max",
              variant_.name);
  MUVLA_CHECK(0 <= empty_min_ && empty_min_ <= empty_max_,
              "{}: need 0 <= empty_min <= empty_max", variant_.name);
  const int c_max = fixed_cue_ > 0 ? fixed_cue_ : cue_max_;
  const int e_max = fixed_empty_ > 0 ? fixed_empty_ : empty_max_;
  int horizon = Param(params, "horizon");
  if (horizon <= 0) horizon = std::max(kDefaultHorizon, c_max + e_max + kMinFreeSteps);
  MUVLA_CHECK(horizon > c_max + e_max, "{}: horizon {} leaves no free step after C+E = {}",
              variant_.name, horizon, c_max + e_max);
  params["horizon"] = horizon;

  spec_.name = variant_.name;
  spec_.family = variant_.family;
  spec_.horizon = horizon;
  spec_.instruction = variant_.instruction;
  spec_.image_size = kImageSize;
  spec_.success_terminates = false;
  if (!render_) spec_.cameras.clear();
  spec_.params = params;
  spec_.params["num_candidates"] = n;

  // --- the shared model and this instance's data
  std::vector<SceneObject> objects;
  for (const CueRecallObject& o : variant_.objects) {
    SceneObject so;
    so.geoms = ShapeGeoms(o.shape);
    for (int c = 0; c < 3; ++c) so.rgb[c] = o.colour.rgb[c] / 255.0;
    objects.push_back(so);
  }
  model_ = CompileModel(BuildTabletopXml(objects));
  const mjModel* m = model_.get();
  data_.reset(mj_makeData(m));
  scratch_.reset(mj_makeData(m));
  MUVLA_CHECK(data_ && scratch_, "{}: mj_makeData failed", variant_.name);
  panda_ = PandaIds::FromModel(m);
  for (int k = 0; k < n; ++k) {
    const std::string name = "obj" + std::to_string(k);
    const int body = mj_name2id(m, mjOBJ_BODY, name.c_str());
    MUVLA_CHECK(body >= 0, "{}: model lacks body {}", variant_.name, name);
    const int joint = m->body_jntadr[body];
    body_id_.push_back(body);
    qpos_adr_.push_back(m->jnt_qposadr[joint]);
    dof_adr_.push_back(m->jnt_dofadr[joint]);
  }
  if (render_) renderer_ = std::make_unique<Renderer>(m, kImageSize, kImageSize);
  Reset(0);
}

std::string CueRecallTask::phase() const {
  if (t_ < cue_steps_) return "cue";
  if (t_ < cue_steps_ + empty_steps_) return "empty";
  return "act";
}

std::map<std::string, double> CueRecallTask::episode_info() const {
  const CueRecallObject& o = variant_.objects[target_];
  const std::array<double, 3>& goal = candidates_[target_];
  std::map<std::string, double> info = {{"cue_steps", cue_steps_},
          {"empty_steps", empty_steps_},
          {"target", target_},
          {"target_shape", int(o.shape)},
          {"num_candidates", double(variant_.objects.size())},
          // privileged goal (world frame, m) and the first step it can be seen (the reveal)
          {"goal_x", goal[0]},
          {"goal_y", goal[1]},
          {"goal_z", goal[2]},
          {"goal_from", cue_steps_ + empty_steps_},
          // how the scripted expert settles (demonstrations before session 16 lack it: 0.04)
          {"expert_hover", expert_hover_}};
  // every candidate's place by identity (object k is always the same shape and colour), for the
  // object head (model.object_slots); visible from goal_from as well
  for (size_t k = 0; k < candidates_.size(); ++k) {
    const std::string p = "object" + std::to_string(k) + "_";
    info[p + "x"] = candidates_[k][0];
    info[p + "y"] = candidates_[k][1];
    info[p + "z"] = candidates_[k][2];
  }
  return info;
}

std::map<std::string, double> CueRecallTask::episode_outcome() const {
  if (closest_.empty() || t_ <= cue_steps_ + empty_steps_) return {};
  const int chosen = int(std::min_element(closest_.begin(), closest_.end()) - closest_.begin());
  return {{"chosen_correct", chosen == target_ ? 1.0 : 0.0},
          {"chosen_min_distance", closest_[chosen]},
          {"target_min_distance", closest_[target_]}};
}

int CueRecallTask::mujoco_warnings() const {
  int count = 0;
  for (int i = 0; i < mjNWARNING; ++i) count += data_->warning[i].number;
  return count;
}

core::Observation CueRecallTask::Reset(uint64_t seed) { return ResetWithTarget(seed, -1); }

core::Observation CueRecallTask::ResetCounterfactual(uint64_t seed, int cue_variant) {
  const int n = int(variant_.objects.size());
  return ResetWithTarget(seed, ((cue_variant % n) + n) % n);
}

core::Observation CueRecallTask::ResetWithTarget(uint64_t seed, int forced_target) {
  const mjModel* m = model_.get();
  mjData* d = data_.get();
  mj_resetData(m, d);  // every object at its parking pose (qpos0)
  seed_ = seed;
  t_ = 0;
  success_once_ = false;
  prev_action_ = {};
  have_expert_ref_ = false;

  core::Rng arm_rng(core::DeriveSeed(seed, kStreamArm));
  ResetPanda(m, d, panda_, &arm_rng);

  core::Rng phase_rng(core::DeriveSeed(seed, kStreamPhases));
  cue_steps_ = fixed_cue_ > 0 ? fixed_cue_ : int(phase_rng.UniformInt(cue_min_, cue_max_));
  empty_steps_ =
      fixed_empty_ > 0 ? fixed_empty_ : int(phase_rng.UniformInt(empty_min_, empty_max_));

  const int n = int(variant_.objects.size());
  core::Rng target_rng(core::DeriveSeed(seed, kStreamTarget));
  const int drawn = int(target_rng.UniformInt(0, n - 1));
  target_ = forced_target >= 0 ? forced_target : drawn;
  instruction_ = name_target_ != 0 ? NamingInstruction(variant_, target_) : variant_.instruction;

  core::Rng layout_rng(core::DeriveSeed(seed, kStreamLayout));
  Layout(&layout_rng);

  closest_.assign(n, std::numeric_limits<double>::infinity());
  frozen_.assign(n, true);
  frozen_pose_.resize(n);
  for (int k = 0; k < n; ++k) frozen_pose_[k] = ParkingPosition(k);
  const double cue_z = std::max(kObjectZ, kCueClearance - ShapeLowestZ(variant_.objects[target_].shape));
  frozen_pose_[target_] = {0.0, 0.0, cue_z};
  HoldFrozenBodies();
  mj_forward(m, d);
  return Observe();
}

void CueRecallTask::Layout(core::Rng* rng) {
  const int n = int(variant_.objects.size());
  const std::vector<Vec2> nominal = NominalLayout(variant_.layout, n);
  std::vector<Vec2> p;
  if (variant_.layout == CueRecallLayout::kLineSpread) {
    p = JitterUntil(nominal, 0.01, 0.06, 50, rng);
    // spread pass: enforce >= 0.09 spacing, clamp y, stretch y about its mean by ×2
    for (int i = 0; i < 80 && MinSpacing(p) < 0.09; ++i) {
      std::vector<Vec2> q = Jittered(p, 0.012, rng);
      if (MinSpacing(q) >= 0.09) p = q;
    }
    double mean_y = 0;
    for (Vec2& v : p) {
      v[1] = std::min(0.5, std::max(-0.5, v[1]));
      mean_y += v[1] / n;
    }
    for (Vec2& v : p) v[1] = mean_y + 2.0 * (v[1] - mean_y);
  } else if (variant_.layout == CueRecallLayout::kArc) {
    p = JitterUntil(nominal, 0.01, 0.06, 50, rng);
  } else {
    p = JitterBest(nominal, 0.01, 0.06, 20, rng);
  }
  // random permutation of the positions among the objects (Fisher-Yates)
  std::vector<int> perm(n);
  for (int k = 0; k < n; ++k) perm[k] = k;
  for (int k = n - 1; k > 0; --k) std::swap(perm[k], perm[rng->UniformInt(0, k)]);
  candidates_.resize(n);
  for (int k = 0; k < n; ++k) candidates_[k] = {p[perm[k]][0], p[perm[k]][1], kObjectZ};
}

void CueRecallTask::SetBodyPose(int k, const std::array<double, 3>& pos) {
  mjData* d = data_.get();
  mjtNum* q = d->qpos + qpos_adr_[k];
  q[0] = pos[0];
  q[1] = pos[1];
  q[2] = pos[2];
  q[3] = 1;
  q[4] = q[5] = q[6] = 0;
  for (int i = 0; i < 6; ++i) d->qvel[dof_adr_[k] + i] = 0;
}

void CueRecallTask::HoldFrozenBodies() {
  for (size_t k = 0; k < frozen_.size(); ++k) {
    if (frozen_[k]) SetBodyPose(int(k), frozen_pose_[k]);
  }
}

void CueRecallTask::UpdatePhase() {
  const int n = int(variant_.objects.size());
  if (t_ == cue_steps_) frozen_pose_[target_] = ParkingPosition(target_);  // hide the cue
  if (t_ == cue_steps_ + empty_steps_) {  // reveal at the stored poses, zero velocity
    for (int k = 0; k < n; ++k) {
      frozen_[k] = false;
      SetBodyPose(k, candidates_[k]);
    }
  }
  HoldFrozenBodies();
}

StepResult CueRecallTask::Step(const core::Action& action) {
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
  if (t_ >= cue_steps_ + empty_steps_) {
    for (int i = 0; i < core::kActionDim; ++i) applied[i] = std::min(1.0f, std::max(-1.0f, action[i]));
  }
  JointTargets targets;
  ApplyEeDeltaPose(m, d, scratch_.get(), panda_, applied, &targets);
  for (int s = 0; s < kSubsteps; ++s) {
    StepWithDrives(m, d, panda_, targets);
    HoldFrozenBodies();
  }
  ++t_;
  UpdatePhase();
  mj_forward(m, d);

  StepResult result;
  const double dist = TcpDistance(target_);
  const bool acting = phase() == "act";
  if (acting) {
    for (size_t k = 0; k < closest_.size(); ++k) closest_[k] = std::min(closest_[k], TcpDistance(int(k)));
  }
  const double qvel = ArmMaxQvel(d, panda_);
  const bool placed = acting && dist <= kSuccessDistance;
  const bool is_static = qvel <= kStaticQvel;
  result.success = placed && is_static;
  success_once_ = success_once_ || result.success;
  if (result.success) {
    result.reward = 1.0f;
  } else {
    double qnorm = 0, anorm = 0, danorm = 0;
    for (int i = 0; i < kArmDof; ++i) qnorm += d->qvel[panda_.dof_adr[i]] * d->qvel[panda_.dof_adr[i]];
    for (int i = 0; i < core::kActionDim; ++i) {
      anorm += applied[i] * applied[i];
      danorm += (applied[i] - prev_action_[i]) * (applied[i] - prev_action_[i]);
    }
    qnorm = std::sqrt(qnorm);
    double r = (1 - std::tanh(10 * dist)) + 0.5 * (1 - std::tanh(5 * qnorm)) +
               0.5 * (is_static && placed ? 1 : 0);
    if (variant_.smoothness_penalty) {
      r -= 0.02 * std::tanh(2 * std::sqrt(anorm)) + 0.01 * std::tanh(2 * qnorm);
      if (t_ > 1) r -= 0.05 * std::tanh(5 * std::sqrt(danorm));
    }
    result.reward = float(r / 3.0);
  }
  prev_action_ = applied;
  result.truncated = t_ >= spec_.horizon;
  physics_s_ += std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  result.observation = Observe();
  return result;
}

std::vector<ObjectPlace> CueRecallTask::ObjectPlaces() const {
  const mjData* d = data_.get();
  std::vector<ObjectPlace> places(variant_.objects.size());
  for (size_t k = 0; k < places.size(); ++k) {
    const mjtNum* c = d->xpos + 3 * body_id_[k];
    places[k].pos = {c[0], c[1], c[2]};
    places[k].visible = !IsParked(places[k].pos);
  }
  return places;
}

double CueRecallTask::TcpDistance(int k) const {
  const mjData* d = data_.get();
  const mjtNum* c = d->xpos + 3 * body_id_[k];
  const mjtNum* p = d->site_xpos + 3 * panda_.tcp_site;
  return std::sqrt((c[0] - p[0]) * (c[0] - p[0]) + (c[1] - p[1]) * (c[1] - p[1]) +
                   (c[2] - p[2]) * (c[2] - p[2]));
}

core::Observation CueRecallTask::Observe() {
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
    render_s_ += std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  }
  return obs;
}

core::Action CueRecallTask::ExpertAction() {
  core::Action a{};
  if (done() || t_ <= cue_steps_ + empty_steps_) return a;  // frozen phases + 1 buffer step
  const mjData* d = data_.get();
  const TcpPose tcp = ReadTcp(model_.get(), d, panda_);
  if (!have_expert_ref_) {
    expert_ref_quat_ = tcp.quat;
    have_expert_ref_ = true;
  }
  const mjtNum* c = d->xpos + 3 * body_id_[target_];
  constexpr double kFunnel = 1.5;     // extra height per metre of horizontal distance
  constexpr double kFunnelMax = 0.10;
  constexpr double kGain = 1.0;       // fraction of the remaining error commanded per step
  const double dxy = std::hypot(c[0] - tcp.pos[0], c[1] - tcp.pos[1]);
  const double goal[3] = {c[0], c[1],
                          c[2] + expert_hover_ + std::min(kFunnelMax, kFunnel * dxy)};
  for (int i = 0; i < 3; ++i) {
    a[i] = float(std::min(1.0, std::max(-1.0, kGain * (goal[i] - tcp.pos[i]) / kPosScale)));
  }
  const auto rot = RotationActionBetween(tcp.quat, expert_ref_quat_);
  for (int i = 0; i < 3; ++i) a[3 + i] = float(std::min(1.0, std::max(-1.0, rot[i])));
  a[6] = 0.0f;
  return a;
}

}  // namespace muvla::sim
