#include "train/train_config.h"

#include <cmath>

#include <nlohmann/json.hpp>

#include "core/config.h"
#include "core/error.h"
#include "core/json_file.h"

namespace muvla::train {

#define MUVLA_TRAIN_FIELDS(X)                                                                  \
  X(data) X(loader) X(batch) X(seed) X(augment) X(gripper_normalized) X(write_rule) X(tbptt_k)  \
  X(loss_dims) X(loss) X(goal_loss_weight) X(goal_steps) X(onset_weight) X(object_loss_weight)         \
  X(heatmap_loss_weight) X(heatmap_sigma) X(cue_loss_weight) X(action_loss_weight)            \
  X(hindsight_loss_weight)                                                                      \
  X(ema_alpha) X(steps) X(grad_accum) X(lr) X(schedule) X(warmup_steps) X(warmup_start)         \
  X(lr_min_ratio) X(decay_step) X(weight_decay) X(beta1) X(beta2) X(adam_eps) X(grad_clip)      \
  X(log_every) X(checkpoint_every) X(threads) X(out) X(init) X(init_fresh)

void TrainConfig::Validate() const {
  MUVLA_CHECK(loss == "l1" || loss == "mse", "train config: loss must be l1 or mse, got '{}'", loss);
  MUVLA_CHECK(loss_dims == "varying" || loss_dims == "all",
              "train config: loss_dims must be varying or all, got '{}'", loss_dims);
  MUVLA_CHECK(loader == "episodic" || loader == "shuffled",
              "train config: loader must be episodic or shuffled, got '{}'", loader);
  MUVLA_CHECK(write_rule == "tbptt" || write_rule == "ema",
              "train config: write_rule must be tbptt or ema, got '{}'", write_rule);
  MUVLA_CHECK(schedule == "cosine" || schedule == "multistep" || schedule == "constant",
              "train config: schedule must be cosine, multistep or constant, got '{}'", schedule);
  MUVLA_CHECK(batch >= 1, "train config: batch must be >= 1, got {}", batch);
  MUVLA_CHECK(tbptt_k >= 1, "train config: tbptt_k must be >= 1, got {}", tbptt_k);
  MUVLA_CHECK(ema_alpha >= 0 && ema_alpha <= 1, "train config: ema_alpha must be in [0, 1]");
  MUVLA_CHECK(steps >= 1 && grad_accum >= 1, "train config: steps and grad_accum must be >= 1");
  MUVLA_CHECK(lr > 0, "train config: lr must be > 0");
  MUVLA_CHECK(std::isfinite(goal_loss_weight) && goal_loss_weight >= 0,
              "train config: goal_loss_weight must be finite and >= 0, got {}", goal_loss_weight);
  MUVLA_CHECK(goal_steps == "visible" || goal_steps == "until_onset",
              "train config: goal_steps must be visible or until_onset, got '{}'", goal_steps);
  MUVLA_CHECK(std::isfinite(object_loss_weight) && object_loss_weight >= 0,
              "train config: object_loss_weight must be finite and >= 0, got {}",
              object_loss_weight);
  MUVLA_CHECK(std::isfinite(action_loss_weight) && action_loss_weight >= 0,
              "train config: action_loss_weight must be finite and >= 0, got {}",
              action_loss_weight);
  MUVLA_CHECK(std::isfinite(heatmap_loss_weight) && heatmap_loss_weight >= 0,
              "train config: heatmap_loss_weight must be finite and >= 0, got {}",
              heatmap_loss_weight);
  MUVLA_CHECK(std::isfinite(heatmap_sigma) && heatmap_sigma > 0,
              "train config: heatmap_sigma must be finite and > 0, got {}", heatmap_sigma);
  MUVLA_CHECK(std::isfinite(cue_loss_weight) && cue_loss_weight >= 0,
              "train config: cue_loss_weight must be finite and >= 0, got {}", cue_loss_weight);
  MUVLA_CHECK(std::isfinite(hindsight_loss_weight) && hindsight_loss_weight >= 0,
              "train config: hindsight_loss_weight must be finite and >= 0, got {}",
              hindsight_loss_weight);
  MUVLA_CHECK(action_loss_weight > 0 || goal_loss_weight > 0 || object_loss_weight > 0 ||
                  heatmap_loss_weight > 0 || cue_loss_weight > 0 || hindsight_loss_weight > 0,
              "train config: action_loss_weight = 0 needs an auxiliary loss (goal_loss_weight, "
              "object_loss_weight, heatmap_loss_weight, cue_loss_weight or hindsight_loss_weight "
              "> 0), else nothing is trained");
  MUVLA_CHECK(std::isfinite(onset_weight) && onset_weight >= 0,
              "train config: onset_weight must be finite and >= 0, got {}", onset_weight);
  MUVLA_CHECK(warmup_steps >= 0 && lr_min_ratio >= 0 && lr_min_ratio <= 1,
              "train config: warmup_steps >= 0 and lr_min_ratio in [0, 1] required");
  MUVLA_CHECK(log_every >= 1 && checkpoint_every >= 0, "train config: log_every >= 1 required");
  MUVLA_CHECK(!(loader == "shuffled" && write_rule == "tbptt" && tbptt_k > 1),
              "train config: the shuffled loader has no temporal order; use tbptt_k = 1");
}

std::string TrainConfig::ToJson() const {
  nlohmann::ordered_json j;
#define X(f) j[#f] = f;
  MUVLA_TRAIN_FIELDS(X)
#undef X
  return j.dump(2);
}

TrainConfig TrainConfig::FromJson(const std::string& text, const std::string& source) {
  nlohmann::json j;
  try {
    j = nlohmann::json::parse(text);
  } catch (const nlohmann::json::exception& e) {
    MUVLA_FAIL("{}: train config is not valid JSON: {}", source, e.what());
  }
  MUVLA_CHECK(j.is_object(), "{}: the train config must be a JSON object, got a {}", source,
              j.type_name());
  TrainConfig c;
#define X(f) core::ReadJsonField(j, #f, c.f, source);
  MUVLA_TRAIN_FIELDS(X)
#undef X
  c.Validate();
  return c;
}

namespace {
void Read(const core::Config& cfg, const std::string& k, int& v) { v = cfg.GetInteger<int>(k, v); }
void Read(const core::Config& cfg, const std::string& k, int64_t& v) { v = cfg.GetInt(k, v); }
void Read(const core::Config& cfg, const std::string& k, uint64_t& v) {
  v = cfg.GetInteger<uint64_t>(k, v);
}
void Read(const core::Config& cfg, const std::string& k, float& v) {
  v = cfg.GetFloat(k, v);
}
void Read(const core::Config& cfg, const std::string& k, bool& v) { v = cfg.GetBool(k, v); }
void Read(const core::Config& cfg, const std::string& k, std::string& v) {
  v = cfg.GetString(k, v);
}
void Read(const core::Config& cfg, const std::string& k, std::vector<std::string>& v) {
  v = cfg.GetStrings(k, v);
}
}  // namespace

TrainConfig TrainConfig::FromConfig(const core::Config& cfg, const TrainConfig& base) {
  TrainConfig c = base;
#define X(f) Read(cfg, "train." #f, c.f);
  MUVLA_TRAIN_FIELDS(X)
#undef X
  c.Validate();
  return c;
}

double LearningRate(const TrainConfig& c, int64_t step) {
  const double peak = c.lr;
  if (c.schedule == "constant") return peak;
  if (c.schedule == "multistep") {
    const int64_t decay = c.decay_step > 0 ? c.decay_step : int64_t(0.8 * double(c.steps));
    return step >= decay ? 0.1 * peak : peak;
  }
  // cosine with linear warmup from warmup_start·peak, decaying to lr_min_ratio·peak
  if (step < c.warmup_steps) {
    const double f = double(step) / double(c.warmup_steps);
    return peak * (c.warmup_start + (1.0 - c.warmup_start) * f);
  }
  const double span = double(std::max<int64_t>(1, c.steps - c.warmup_steps));
  const double progress = std::min(1.0, double(step - c.warmup_steps) / span);
  const double cosine = 0.5 * (1.0 + std::cos(M_PI * progress));
  return peak * (c.lr_min_ratio + (1.0 - c.lr_min_ratio) * cosine);
}

}  // namespace muvla::train
