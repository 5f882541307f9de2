#include "sim/tasks/delayed_cue/delayed_cue.h"

#include <algorithm>
#include <array>
#include <cmath>

#include "core/error.h"
#include "core/rng.h"

namespace muvla::sim {
namespace {

constexpr double kStepSize = 0.25;      // agent displacement per unit action
constexpr double kSuccessRadius = 0.1;
constexpr double kStaticMove = 0.02;
constexpr double kRowY = 0.5;
constexpr double kSquareHalf = 0.25;    // candidate half-size (world units): 4 px at 32 px
constexpr double kCueHalf = 0.25;
constexpr double kAgentRadius = 0.06;

// The RememberColor palette (mikasa-tasks.md §7), RGB 0-255.
constexpr std::array<std::array<uint8_t, 3>, 9> kPalette = {{{255, 0, 0},
                                                             {0, 255, 0},
                                                             {0, 0, 255},
                                                             {255, 255, 0},
                                                             {255, 0, 255},
                                                             {0, 255, 255},
                                                             {128, 0, 0},
                                                             {255, 128, 0},
                                                             {0, 128, 128}}};

class DelayedCueTask final : public Task {
 public:
  explicit DelayedCueTask(TaskSpec spec) : spec_(std::move(spec)) {
    n_ = int(spec_.params.at("num_candidates"));
    MUVLA_CHECK(n_ >= 2 && n_ <= int(kPalette.size()),
                "DelayedCue: num_candidates must be in [2, {}], got {}", kPalette.size(), n_);
    size_ = int(spec_.params.at("image_size"));
    shuffle_ = spec_.params.at("shuffle") != 0.0;
    MUVLA_CHECK(size_ >= 8 && size_ <= 512, "DelayedCue: image_size must be in [8, 512], got {}",
                size_);
  }

  const TaskSpec& spec() const override { return spec_; }

  core::Observation Reset(uint64_t seed) override { return ResetCounterfactual(seed, -1); }

  core::Observation ResetCounterfactual(uint64_t seed, int cue_variant) override {
    core::Rng rng(core::DeriveSeed(seed, 0xDC));
    const int fixed_cue = int(spec_.params.at("cue_steps"));
    const int fixed_empty = int(spec_.params.at("empty_steps"));
    const int c = int(rng.UniformInt(1, 5));
    const int e = int(rng.UniformInt(1, 5));
    cue_steps_ = fixed_cue > 0 ? fixed_cue : c;
    empty_steps_ = fixed_empty > 0 ? fixed_empty : e;
    for (int i = 0; i < n_; ++i) colour_of_slot_[i] = i;
    for (int i = n_ - 1; i > 0; --i) {
      const int j = int(rng.UniformInt(0, i));  // drawn either way: same stream for both layouts
      if (shuffle_) std::swap(colour_of_slot_[i], colour_of_slot_[j]);
    }
    target_colour_ = int(rng.UniformInt(0, n_ - 1));
    if (cue_variant >= 0) target_colour_ = (target_colour_ + 1 + cue_variant % (n_ - 1)) % n_;
    for (int i = 0; i < n_; ++i)
      if (colour_of_slot_[i] == target_colour_) target_slot_ = i;
    x_ = rng.Uniform(-0.1, 0.1);
    y_ = -0.8 + rng.Uniform(-0.05, 0.05);
    last_move_ = 0.0;
    t_ = 0;
    success_once_ = false;
    return Observe();
  }

  StepResult Step(const core::Action& action) override {
    MUVLA_CHECK(!done(), "DelayedCue: Step() after the episode ended (t = {}, horizon {})", t_,
                spec_.horizon);
    for (int i = 0; i < core::kActionDim; ++i)
      MUVLA_CHECK(std::isfinite(action[i]), "DelayedCue: action[{}] is not finite ({})", i,
                  action[i]);
    double ax = std::clamp(double(action[0]), -1.0, 1.0);
    double ay = std::clamp(double(action[1]), -1.0, 1.0);
    if (t_ < cue_steps_ + empty_steps_) ax = ay = 0.0;  // action freezing
    const double nx = std::clamp(x_ + kStepSize * ax, -1.0, 1.0);
    const double ny = std::clamp(y_ + kStepSize * ay, -1.0, 1.0);
    last_move_ = std::hypot(nx - x_, ny - y_);
    x_ = nx;
    y_ = ny;
    ++t_;
    StepResult result;
    result.success = Success();
    success_once_ = success_once_ || result.success;
    result.truncated = t_ >= spec_.horizon;
    result.reward = result.success ? 1.0f : 0.0f;
    result.observation = Observe();
    return result;
  }

  core::Action ExpertAction() override {
    core::Action a{};
    a[6] = 1.0f;
    if (t_ < cue_steps_ + empty_steps_) return a;
    // Straight line to the target: the displacement in step units, scaled down so that neither
    // component exceeds 1. The lateral action is then one value per episode while moving (its
    // sign names the cued square), not a short burst followed by zeros.
    const double dx = (SlotX(target_slot_) - x_) / kStepSize;
    const double dy = (kRowY - y_) / kStepSize;
    const double scale = std::max({1.0, std::fabs(dx), std::fabs(dy)});
    a[0] = float(dx / scale);
    a[1] = float(dy / scale);
    return a;
  }

  int elapsed_steps() const override { return t_; }
  bool success_once() const override { return success_once_; }
  bool done() const override { return t_ >= spec_.horizon; }
  std::string phase() const override {
    if (t_ < cue_steps_) return "cue";
    if (t_ < cue_steps_ + empty_steps_) return "empty";
    return "act";
  }
  std::string instruction() const override { return spec_.instruction; }
  std::map<std::string, double> episode_info() const override {
    return {{"cue_steps", cue_steps_},
            {"empty_steps", empty_steps_},
            {"target_colour", target_colour_},
            {"target", target_colour_},  // the cue's class, as the Remember* families record it
            {"target_slot", target_slot_}};
  }

 private:
  double SlotX(int slot) const { return -0.8 + 1.6 * slot / (n_ - 1); }

  bool Success() const {
    return std::hypot(x_ - SlotX(target_slot_), y_ - kRowY) <= kSuccessRadius &&
           last_move_ < kStaticMove;
  }

  // Paints the scene into an image covering world [cx - half, cx + half] x [cy - half, cy + half]
  // (image up = world +y).
  core::Image Paint(double cx, double cy, double half) const {
    core::Image img(size_, size_, 3);
    const std::string ph = phase();
    for (int r = 0; r < size_; ++r) {
      const double wy = cy + half - (r + 0.5) * 2 * half / size_;
      for (int col = 0; col < size_; ++col) {
        const double wx = cx - half + (col + 0.5) * 2 * half / size_;
        std::array<uint8_t, 3> rgb = {40, 40, 48};  // table
        if (std::fabs(wx) > 1.0 || std::fabs(wy) > 1.0) rgb = {0, 0, 0};
        if (ph == "cue" && std::fabs(wx) <= kCueHalf && std::fabs(wy) <= kCueHalf)
          rgb = kPalette[target_colour_];
        if (ph == "act") {
          for (int s = 0; s < n_; ++s)
            if (std::fabs(wx - SlotX(s)) <= kSquareHalf && std::fabs(wy - kRowY) <= kSquareHalf)
              rgb = kPalette[colour_of_slot_[s]];
        }
        if (std::hypot(wx - x_, wy - y_) <= kAgentRadius) rgb = {255, 255, 255};
        uint8_t* p = img.at(r, col);
        p[0] = rgb[0];
        p[1] = rgb[1];
        p[2] = rgb[2];
      }
    }
    return img;
  }

  core::Observation Observe() const {
    core::Observation obs;
    obs.cameras.emplace_back("base", Paint(0.0, 0.0, 1.0));
    obs.cameras.emplace_back("wrist", Paint(x_, y_, 0.5));
    obs.proprio = {float(x_), float(y_), 0.f, 0.f, 0.f, 0.f, 1.f};
    obs.instruction = spec_.instruction;
    obs.step = t_;
    obs.phase = phase();
    return obs;
  }

  TaskSpec spec_;
  int n_ = 3, size_ = 32;
  bool shuffle_ = false;
  int cue_steps_ = 1, empty_steps_ = 1, target_colour_ = 0, target_slot_ = 0, t_ = 0;
  std::array<int, 9> colour_of_slot_{};
  double x_ = 0, y_ = 0, last_move_ = 0;
  bool success_once_ = false;
};

}  // namespace

std::unique_ptr<Task> MakeDelayedCueTask(int num_candidates, bool shuffle,
                                         const TaskParams& overrides) {
  TaskSpec spec;
  spec.name = std::string(shuffle ? "DelayedCueShuffled" : "DelayedCue") +
              std::to_string(num_candidates) + "-v0";
  spec.family = "DelayedCue";
  spec.instruction = "Observe the square's color, wait, then go to the square of the same color.";
  spec.params = {{"num_candidates", num_candidates},
                 {"cue_steps", 0},
                 {"empty_steps", 0},
                 {"image_size", 32},
                 {"horizon", 25},
                 {"shuffle", shuffle ? 1 : 0}};
  for (const auto& [key, value] : overrides) {
    std::string valid;
    for (const auto& [k, v] : spec.params) valid += (valid.empty() ? "" : ", ") + k;
    MUVLA_CHECK(spec.params.count(key), "{}: unknown task parameter '{}' (valid: {})", spec.name,
                key, valid);
    spec.params[key] = value;
  }
  spec.horizon = int(spec.params["horizon"]);
  MUVLA_CHECK(spec.horizon >= 1, "{}: horizon must be >= 1", spec.name);
  spec.image_size = int(spec.params["image_size"]);
  return std::make_unique<DelayedCueTask>(std::move(spec));
}

}  // namespace muvla::sim
