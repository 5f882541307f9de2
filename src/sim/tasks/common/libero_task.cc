#include "sim/tasks/common/libero_task.h"

#include <algorithm>
#include <cmath>

#include "core/error.h"
#include "core/rng.h"
#include "sim/tasks/common/expert_util.h"
#include "sim/tasks/common/tabletop_task.h"

namespace muvla::sim {

namespace {

using Vec3 = std::array<double, 3>;

constexpr uint64_t kStreamScene = 1;
constexpr double kJitter = 0.01;       // m, per axis (0.005 for an item standing on another)
constexpr double kCubeYawJitter = 0.1; // rad
constexpr double kGraspForce = 0.2;    // N per pad: "grasped" for the goals
constexpr double kCarryZ = 0.16;       // TCP height while carrying
constexpr double kHoverAbove = 0.07;   // TCP this far above the grasp point before descending
constexpr double kPushHover = 0.08;    // TCP height when moving behind an item to push
constexpr double kPadHalf = 0.01;      // finger pad half thickness (the paddle's depth)
constexpr double kPushLateral = 0.012; // m off the push line: re-centre
constexpr double kPushStroke = 0.03;   // m ahead of the paddle per push step
// Gripper actions (finger target -0.01 + (a + 1) / 2 · 0.05 m per finger): closing, holding
// (0.015 m, 5 mm inside a 4 cm item's faces: ≈ 5 N per pad) and released (0.0275 m).
constexpr float kCloseAction = -0.6f;
constexpr float kGripAction = 0.0f;
constexpr float kReleaseAction = 0.5f;
// Carrying speed limit (action units): the pads hold a cylinder at two points, about whose
// line it swings and slips out when carried faster (18/20 at 0.6 against 39/40 at 0.3 on
// LiberoGoal4, `expert_probe`).
constexpr double kCarryLimit = 0.6, kCylinderCarryLimit = 0.3;
constexpr int kStageLimit = 40;        // steps before a stuck stage gives up (see below)

// Geometry of an item kind: the body origin's height when it rests on the table, how far its
// top is above the origin, its footprint radius and, for the small items, its grasp width.
struct KindGeometry {
  double rest_z, top, radius, width;
};
KindGeometry Geometry(LiberoKind kind) {
  switch (kind) {
    case LiberoKind::kCube: return {0.02, 0.02, 0.02, 0.04};
    case LiberoKind::kCylinder: return {0.03, 0.03, 0.02, 0.04};
    case LiberoKind::kPlate: return {0.01, 0.01, 0.07, 0};
    case LiberoKind::kBowl: return {0.0, 0.042, 0.065, 0};
    case LiberoKind::kBlock: return {0.015, 0.015, 0.045, 0};
  }
  return {0, 0, 0, 0};
}
constexpr double kBowlFloor = 0.006;  // the bowl's floor top above its origin
constexpr double kInReach = 0.045;    // kIn: from the bowl's axis
constexpr double kInDepth = 0.02;     // kIn: the item's bottom above the bowl's floor

bool Graspable(LiberoKind k) { return k == LiberoKind::kCube || k == LiberoKind::kCylinder; }

// How far the goal's item may stand from the support's axis and still be on it.
double OnReach(LiberoKind support) {
  switch (support) {
    case LiberoKind::kPlate: return 0.055;
    case LiberoKind::kBlock: return 0.035;
    case LiberoKind::kCube: return 0.015;
    default: return 0;
  }
}

SceneObject ItemObject(const LiberoItem& item) {
  SceneObject o;
  o.rgb = item.rgb;
  GeomSpec g;
  switch (item.kind) {
    case LiberoKind::kCube:
      g.type = "box";
      g.size = {0.02, 0.02, 0.02};
      o.geoms = {g};
      break;
    case LiberoKind::kCylinder:
      g.type = "cylinder";
      g.size = {0.02, 0.03, 0};
      o.geoms = {g};
      break;
    case LiberoKind::kPlate:
      g.type = "cylinder";
      g.size = {0.07, 0.01, 0};
      o.geoms = {g};
      break;
    case LiberoKind::kBlock:
      g.type = "box";
      g.size = {0.045, 0.045, 0.015};
      o.geoms = {g};
      break;
    case LiberoKind::kBowl: {
      g.type = "cylinder";
      g.size = {0.065, kBowlFloor / 2, 0};
      g.pos = {0, 0, kBowlFloor / 2};
      o.geoms.push_back(g);
      constexpr int kWalls = 12;
      for (int i = 0; i < kWalls; ++i) {
        const double a = 2 * M_PI * i / kWalls;
        GeomSpec w;
        w.type = "box";
        w.size = {0.004, 0.0175, 0.021};
        w.pos = {0.061 * std::cos(a), 0.061 * std::sin(a), 0.021};
        w.quat = YawQuat(a);
        o.geoms.push_back(w);
      }
      break;
    }
  }
  return o;
}

bool IsDrawn(const std::array<double, 2>& p) { return std::isnan(p[0]) || std::isnan(p[1]); }

void CheckDef(const std::string& name, const LiberoTaskDef& def) {
  const int n = int(def.items.size());
  MUVLA_CHECK(n > 0, "{}: no items", name);
  MUVLA_CHECK(def.place.size() == def.items.size(), "{}: {} places for {} items", name,
              def.place.size(), n);
  MUVLA_CHECK(!def.instruction.empty(), "{}: no instruction", name);
  MUVLA_CHECK(!def.goals.empty(), "{}: no goals", name);
  int drawn = 0;
  for (const auto& p : def.place) drawn += IsDrawn(p);
  MUVLA_CHECK(def.on.empty() || def.on.size() == def.items.size(), "{}: {} supports for {} items",
              name, def.on.size(), n);
  for (size_t k = 0; k < def.on.size(); ++k) {
    const int u = def.on[k];
    if (u < 0) continue;
    MUVLA_CHECK(u < n && u != int(k) && !IsDrawn(def.place[size_t(u)]) &&
                    !IsDrawn(def.place[k]) && (def.on[size_t(u)] < 0) &&
                    OnReach(def.items[size_t(u)].kind) > 0,
                "{}: item {} cannot start on item {}", name, k, u);
  }
  MUVLA_CHECK(drawn == 0 || int(def.slots.size()) <= drawn,
              "{}: {} slots for {} drawn items", name, def.slots.size(), drawn);
  MUVLA_CHECK(drawn == 0 || !def.slots.empty(), "{}: drawn items but no slots", name);
  int drawn_goal_items = 0;  // always shown, so they need a slot each
  for (size_t k = 0; k < def.items.size(); ++k) {
    bool in_goal = false;
    for (const LiberoGoal& g : def.goals) in_goal |= g.item == int(k) || g.onto == int(k);
    drawn_goal_items += in_goal && IsDrawn(def.place[k]);
  }
  MUVLA_CHECK(drawn_goal_items <= int(def.slots.size()), "{}: {} drawn goal items for {} slots",
              name, drawn_goal_items, def.slots.size());
  for (size_t g = 0; g < def.goals.size(); ++g) {
    const LiberoGoal& goal = def.goals[g];
    MUVLA_CHECK(goal.item >= 0 && goal.item < n, "{}: goal {} moves item {} of {}", name, g,
                goal.item, n);
    const LiberoKind kind = def.items[size_t(goal.item)].kind;
    if (goal.type == LiberoGoal::Type::kPush) {
      MUVLA_CHECK(std::abs(std::hypot(goal.direction[0], goal.direction[1]) - 1) < 1e-9 &&
                      (goal.direction[0] == 0 || goal.direction[1] == 0),
                  "{}: goal {} pushes along ({}, {}): an axis direction is needed", name, g,
                  goal.direction[0], goal.direction[1]);
      MUVLA_CHECK(goal.distance > 0, "{}: goal {} pushes by {}", name, g, goal.distance);
      continue;
    }
    MUVLA_CHECK(Graspable(kind), "{}: goal {} carries '{}', which cannot be grasped", name, g,
                def.items[size_t(goal.item)].name);
    MUVLA_CHECK(goal.onto >= 0 && goal.onto < n && goal.onto != goal.item,
                "{}: goal {} puts item {} onto item {}", name, g, goal.item, goal.onto);
    const LiberoKind onto = def.items[size_t(goal.onto)].kind;
    if (goal.type == LiberoGoal::Type::kIn) {
      MUVLA_CHECK(onto == LiberoKind::kBowl, "{}: goal {} puts something in '{}', not a bowl",
                  name, g, def.items[size_t(goal.onto)].name);
    } else {
      MUVLA_CHECK(OnReach(onto) > 0, "{}: goal {} puts something on '{}', which is no support",
                  name, g, def.items[size_t(goal.onto)].name);
    }
  }
}

class LiberoTask final : public TabletopTask {
 public:
  LiberoTask(std::string name, std::string family, const LiberoTaskDef& def, int horizon,
             const TaskParams& overrides)
      : TabletopTask(name, std::move(family), def.instruction, horizon,
                     /*success_terminates=*/true, {}, overrides),
        def_(def) {
    CheckDef(name, def_);
    std::vector<SceneObject> objects;
    for (const LiberoItem& item : def_.items) objects.push_back(ItemObject(item));
    Init(objects);
    Reset(0);
  }

  std::string phase() const override { return "act"; }
  const LiberoTaskDef& definition() const { return def_; }
  std::map<std::string, double> episode_info() const override {
    std::map<std::string, double> info;
    for (size_t k = 0; k < def_.items.size(); ++k) {
      const std::string p = "item" + std::to_string(k) + "_";
      info[p + "shown"] = shown_[k];
      if (shown_[k]) {
        info[p + "x"] = start_[k][0];
        info[p + "y"] = start_[k][1];
      }
    }
    return info;
  }
  std::map<std::string, double> episode_outcome() const override {
    return {{"goals_done", double(goals_done_) / double(def_.goals.size())}};
  }
  core::Action ExpertAction() override;

 protected:
  void ResetEpisode(uint64_t seed, int /*forced_cue*/) override {
    core::Rng rng(core::DeriveSeed(seed, kStreamScene));
    const size_t n = def_.items.size();
    shown_.assign(n, false);
    start_.assign(n, Vec3{0, 0, 0});
    // the drawn items: the goals' first, then the others in a random order, into a random
    // permutation of the slots
    std::vector<int> drawn, required;
    for (size_t k = 0; k < n; ++k) {
      if (!IsDrawn(def_.place[k])) continue;
      bool goal_item = false;
      for (const LiberoGoal& g : def_.goals) goal_item |= g.item == int(k) || g.onto == int(k);
      (goal_item ? required : drawn).push_back(int(k));
    }
    Shuffle(&drawn, &rng);
    std::vector<int> chosen = required;
    for (int k : drawn) {
      if (chosen.size() >= def_.slots.size()) break;
      chosen.push_back(k);
    }
    std::vector<int> slot(def_.slots.size());
    for (size_t i = 0; i < slot.size(); ++i) slot[i] = int(i);
    Shuffle(&slot, &rng);
    std::vector<std::array<double, 2>> xy(n, {kDrawnPlace, kDrawnPlace});
    for (size_t i = 0; i < chosen.size(); ++i) xy[size_t(chosen[i])] = def_.slots[size_t(slot[i])];
    for (size_t k = 0; k < n; ++k) {
      if (!IsDrawn(def_.place[k])) xy[k] = def_.place[k];
    }
    // the items on the table first, then those standing on them
    for (int pass = 0; pass < 2; ++pass) {
      for (size_t k = 0; k < n; ++k) {
        const int under = def_.on.empty() ? -1 : def_.on[k];
        if (IsDrawn(xy[k]) || (under >= 0) != (pass == 1)) continue;  // parked stay parked
        const LiberoKind kind = def_.items[k].kind;
        const double jitter = under >= 0 ? kJitter / 2 : kJitter;
        Vec3 p{xy[k][0], xy[k][1], Geometry(kind).rest_z};
        if (under >= 0) {
          const Vec3& u = start_[size_t(under)];
          p = {u[0], u[1], u[2] + Geometry(Kind(under)).top + Geometry(kind).rest_z};
        }
        p[0] += rng.Uniform(-jitter, jitter);
        p[1] += rng.Uniform(-jitter, jitter);
        const double yaw =
            kind == LiberoKind::kCube ? rng.Uniform(-kCubeYawJitter, kCubeYawJitter) : 0.0;
        start_[k] = p;
        shown_[k] = true;
        SetFreePose(int(k), p, YawQuat(yaw));
      }
    }
    goals_done_ = 0;
    expert_ = {};
  }

  bool Evaluate(const core::Action& /*applied*/, float* reward) override {
    goals_done_ = 0;
    for (const LiberoGoal& g : def_.goals) goals_done_ += Holds(g);
    *reward = float(goals_done_) / float(def_.goals.size());
    return goals_done_ == int(def_.goals.size());
  }

 private:
  struct ExpertState {
    size_t goal = 0;  // the goal being worked on
    int stage = 0;
    int steps = 0;    // in this stage
    double lift_from = 0;  // the item's height when the grasp closed
    bool have_quat = false;
    std::array<double, 4> jaw_y{1, 0, 0, 0};  // vertical hand, jaw along world y
    void Next(int s) {
      stage = s;
      steps = 0;
    }
  };

  static void Shuffle(std::vector<int>* v, core::Rng* rng) {
    for (int i = int(v->size()) - 1; i > 0; --i) {
      std::swap((*v)[size_t(i)], (*v)[size_t(rng->UniformInt(0, i))]);
    }
  }

  LiberoKind Kind(int k) const { return def_.items[size_t(k)].kind; }
  bool Held(int k) const { return IsGrasping(object(k).body, kGraspForce); }

  bool Holds(const LiberoGoal& g) const {
    LiberoPose item{ObjectPos(g.item), ObjectQuat(g.item), start_[size_t(g.item)]};
    LiberoPose onto;
    if (g.onto >= 0) onto = {ObjectPos(g.onto), ObjectQuat(g.onto), start_[size_t(g.onto)]};
    return LiberoGoalHolds(g, Kind(g.item), g.onto >= 0 ? Kind(g.onto) : LiberoKind::kCube,
                           item, onto, g.type != LiberoGoal::Type::kPush && Held(g.item));
  }

  double FingerOpening() const {
    return data()->qpos[panda().finger_qpos_adr[0]] + data()->qpos[panda().finger_qpos_adr[1]];
  }

  void PickPlace(core::Action* a, const LiberoGoal& g, const TcpPose& tcp);
  void Push(core::Action* a, const LiberoGoal& g, const TcpPose& tcp);

  LiberoTaskDef def_;
  std::vector<bool> shown_;
  std::vector<Vec3> start_;
  int goals_done_ = 0;
  ExpertState expert_;
};

// Pick-and-place stages: 0 hover over the item (open), 1 descend to the grasp point, 2 close,
// 3 lift (back to 0 if the item did not come along), 4 carry it over the destination,
// 5 lower it until it rests, 6 open, 7 rise; then the next goal.
void LiberoTask::PickPlace(core::Action* a, const LiberoGoal& g, const TcpPose& tcp) {
  ExpertState& e = expert_;
  const Vec3 o = ObjectPos(g.item);
  const KindGeometry geo = Geometry(Kind(g.item));
  const double grasp_z = o[2];  // at the centre of mass: carrying swings it least
  const Vec3 s = ObjectPos(g.onto);
  const double rest_on = g.type == LiberoGoal::Type::kIn
                             ? s[2] + kBowlFloor + geo.rest_z + 0.008
                             : s[2] + Geometry(Kind(g.onto)).top + geo.rest_z + 0.004;
  auto dxy = [](const Vec3& p, const Vec3& q) { return std::hypot(p[0] - q[0], p[1] - q[1]); };
  switch (e.stage) {
    case 0: {  // hover
      (*a)[6] = 1;
      const Vec3 hover{o[0], o[1], grasp_z + kHoverAbove};
      SetPosition(a, hover, tcp.pos, 1.0);
      if (dxy(hover, tcp.pos) < 0.008 && std::abs(hover[2] - tcp.pos[2]) < 0.02 &&
          FingerOpening() > geo.width + 0.02) {
        e.Next(1);
      }
      break;
    }
    case 1: {  // descend, following the item
      (*a)[6] = 1;
      const Vec3 at{o[0], o[1], grasp_z};
      SetPosition(a, at, tcp.pos, 1.0, 0.5);
      if (dxy(at, tcp.pos) < 0.006 && std::abs(at[2] - tcp.pos[2]) < 0.006) e.Next(2);
      break;
    }
    case 2:  // close
      (*a)[6] = kCloseAction;
      if (FingerOpening() < geo.width + 0.003 || e.steps >= 8) {
        e.Next(3);
        e.lift_from = o[2];
      }
      break;
    case 3: {  // lift
      (*a)[6] = kGripAction;
      SetPosition(a, {tcp.pos[0], tcp.pos[1], kCarryZ}, tcp.pos, 1.0, 0.5);
      if (tcp.pos[2] > e.lift_from + 0.04) {
        if (o[2] < e.lift_from + 0.02 || !Held(g.item)) {
          e.Next(0);  // it slipped: grasp again
        } else if (tcp.pos[2] > kCarryZ - 0.02) {
          e.Next(4);
        }
      }
      break;
    }
    case 4: {  // carry: move the TCP so that the item comes over the destination
      (*a)[6] = kGripAction;
      const Vec3 to{tcp.pos[0] + s[0] - o[0], tcp.pos[1] + s[1] - o[1], kCarryZ};
      SetPosition(a, to, tcp.pos, 1.0,
                  Kind(g.item) == LiberoKind::kCylinder ? kCylinderCarryLimit : kCarryLimit);
      if (!Held(g.item)) {
        e.Next(0);
      } else if (dxy(o, s) < 0.006) {
        e.Next(5);
      }
      break;
    }
    case 5: {  // lower until it rests (or stops going down)
      (*a)[6] = kGripAction;
      const Vec3 to{tcp.pos[0] + s[0] - o[0], tcp.pos[1] + s[1] - o[1],
                    tcp.pos[2] + rest_on - o[2]};
      SetPosition(a, to, tcp.pos, 1.0, 0.3);
      if (o[2] - rest_on < 0.003 || e.steps >= kStageLimit) e.Next(6);
      break;
    }
    case 6:  // open
      (*a)[6] = kReleaseAction;
      if (e.steps >= 3) e.Next(7);
      break;
    default: {  // rise; then the next goal
      (*a)[6] = kReleaseAction;
      SetPosition(a, {tcp.pos[0], tcp.pos[1], kCarryZ}, tcp.pos, 1.0, 0.5);
      if (tcp.pos[2] > o[2] + 0.08 || e.steps >= kStageLimit) {
        ++e.goal;
        e.Next(0);
      }
      break;
    }
  }
}

// Push stages: 0 over the point behind the item (turning the paddle face to the push), 1 down
// to the push height, 2 push in strokes, re-centring when off the line, 3 back off and rise;
// then the next goal.
void LiberoTask::Push(core::Action* a, const LiberoGoal& g, const TcpPose& tcp) {
  ExpertState& e = expert_;
  (*a)[6] = -1;
  const Vec3 o = ObjectPos(g.item);
  const KindGeometry geo = Geometry(Kind(g.item));
  const double ux = g.direction[0], uy = g.direction[1];
  const double back = geo.radius + kPadHalf + 0.006;
  const double push_z = o[2] - geo.rest_z + std::min(0.03, geo.top + geo.rest_z - 0.002);
  const Vec3 behind{o[0] - ux * back, o[1] - uy * back, push_z};
  const Vec3& s0 = start_[size_t(g.item)];
  const double moved = (o[0] - s0[0]) * ux + (o[1] - s0[1]) * uy;
  const double remaining = g.distance + 0.015 - moved;
  // signed offset of the TCP from the line through the item along the push
  const double lateral = -(tcp.pos[0] - o[0]) * uy + (tcp.pos[1] - o[1]) * ux;
  const double along = (tcp.pos[0] - o[0]) * ux + (tcp.pos[1] - o[1]) * uy;
  switch (e.stage) {
    case 0: {
      const Vec3 hover{behind[0], behind[1], push_z + kPushHover};
      SetPosition(a, hover, tcp.pos, 1.0);
      if (std::hypot(hover[0] - tcp.pos[0], hover[1] - tcp.pos[1]) < 0.01 &&
          std::abs(hover[2] - tcp.pos[2]) < 0.02) {
        e.Next(1);
      }
      break;
    }
    case 1:
      SetPosition(a, behind, tcp.pos, 1.0, 0.5);
      if (std::abs(behind[2] - tcp.pos[2]) < 0.006) e.Next(2);
      break;
    case 2: {
      if (remaining <= 0) {
        e.Next(3);
        break;
      }
      if (std::abs(lateral) > kPushLateral || along > -geo.radius) {
        Vec3 p = behind;
        if (along > -geo.radius) p[2] = push_z + kPushHover;  // past its near side: go over it
        SetPosition(a, p, tcp.pos, 1.0, 0.5);
        break;
      }
      // a full stroke ahead even at the end: a short one does not overcome the friction
      SetPosition(a, {behind[0] + ux * kPushStroke, behind[1] + uy * kPushStroke, push_z},
                  tcp.pos, 1.0);
      break;
    }
    default:
      SetPosition(a, {tcp.pos[0] - ux * 0.03, tcp.pos[1] - uy * 0.03, push_z + kPushHover},
                  tcp.pos, 1.0, 0.5);
      if (tcp.pos[2] > push_z + kPushHover - 0.03 || e.steps >= kStageLimit) {
        ++e.goal;
        e.Next(0);
      }
      break;
  }
}

// The scripted expert (privileged: every item's pose). Keeps the hand vertical, the jaw along
// world y (across the items' ±y faces) except while pushing along y, when the paddle's face
// turns to the push.
core::Action LiberoTask::ExpertAction() {
  core::Action a{};
  if (done()) return a;
  const TcpPose tcp = Tcp();
  ExpertState& e = expert_;
  if (!e.have_quat) {
    e.jaw_y = JawAlong({0, 1});
    e.have_quat = true;
  }
  std::array<double, 4> want = e.jaw_y;
  if (e.goal < def_.goals.size()) {
    const LiberoGoal& g = def_.goals[e.goal];
    if (g.type == LiberoGoal::Type::kPush) {
      // the paddle's face (hand x) along y: a quarter turn
      if (g.direction[1] != 0) want = TurnedAboutZ(e.jaw_y, M_PI / 2);
      Push(&a, g, tcp);
    } else {
      PickPlace(&a, g, tcp);
    }
    ++e.steps;
  } else {
    a[6] = kReleaseAction;
  }
  SetRotation(&a, tcp.quat, want);
  return a;
}

}  // namespace

double LiberoFootprint(LiberoKind kind) {
  return kind == LiberoKind::kCube || kind == LiberoKind::kBlock
             ? Geometry(kind).radius * std::sqrt(2.0)  // to a corner
             : Geometry(kind).radius;
}

bool LiberoGoalHolds(const LiberoGoal& g, LiberoKind item_kind, LiberoKind onto_kind,
                     const LiberoPose& item, const LiberoPose& onto, bool held) {
  const auto& a = item.pos;
  if (g.type == LiberoGoal::Type::kPush) {
    const double moved =
        (a[0] - item.start[0]) * g.direction[0] + (a[1] - item.start[1]) * g.direction[1];
    const auto& q = item.quat;
    const double up = 1 - 2 * (q[1] * q[1] + q[2] * q[2]);  // z of the body's z axis
    return moved >= g.distance && up > 0.9;
  }
  if (held) return false;
  const auto& s = onto.pos;
  const double dxy = std::hypot(a[0] - s[0], a[1] - s[1]);
  const double bottom = a[2] - Geometry(item_kind).rest_z;  // the item's lowest point
  if (g.type == LiberoGoal::Type::kIn) {
    return dxy < kInReach && bottom - (s[2] + kBowlFloor) < kInDepth;
  }
  const double gap = bottom - (s[2] + Geometry(onto_kind).top);
  return dxy < OnReach(onto_kind) && gap > -0.008 && gap < 0.01;
}

const LiberoTaskDef* LiberoDefinition(const Task& task) {
  const auto* t = dynamic_cast<const LiberoTask*>(&task);
  return t ? &t->definition() : nullptr;
}

LiberoGoal OnGoal(int item, int onto) {
  LiberoGoal g;
  g.type = LiberoGoal::Type::kOn;
  g.item = item;
  g.onto = onto;
  return g;
}

LiberoGoal InGoal(int item, int bowl) {
  LiberoGoal g = OnGoal(item, bowl);
  g.type = LiberoGoal::Type::kIn;
  return g;
}

LiberoGoal PushGoal(int item, double dx, double dy, double distance) {
  LiberoGoal g;
  g.type = LiberoGoal::Type::kPush;
  g.item = item;
  g.direction = {dx, dy};
  g.distance = distance;
  return g;
}

std::unique_ptr<Task> MakeLiberoTask(std::string name, std::string family,
                                     const LiberoTaskDef& def, int horizon,
                                     const TaskParams& overrides) {
  return std::make_unique<LiberoTask>(std::move(name), std::move(family), def, horizon,
                                      overrides);
}

}  // namespace muvla::sim
