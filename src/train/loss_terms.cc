#include "train/loss_terms.h"

#include "core/error.h"
#include "model/inputs.h"

namespace muvla::train {

torch::Tensor MaskedActionLoss(const torch::Tensor& pred, const torch::Tensor& target,
                               const torch::Tensor& mask, bool squared, torch::Tensor* per_sample,
                               const torch::Tensor& dims) {
  torch::Tensor abs = squared ? (pred - target).pow(2) : (pred - target).abs();  // (B, H, A)
  torch::Tensor A = torch::full({}, double(pred.size(2)), abs.options());
  if (dims.defined()) {
    MUVLA_CHECK(dims.dim() == 1 && dims.size(0) == pred.size(2),
                "MaskedActionLoss: dims must be (A = {}), got {} elements", pred.size(2), dims.numel());
    torch::Tensor weights = dims.to(abs.options());
    abs = abs * weights.view({1, 1, -1});
    A = weights.sum().clamp_min(1);  // stays on the device: no host sync per batch
  }
  torch::Tensor err = abs.sum(-1) * mask;  // (B, H)
  if (per_sample) *per_sample = (err.sum(-1) / (mask.sum(-1).clamp_min(1) * A)).detach();
  return err.sum() / (mask.sum().clamp_min(1) * A);
}

namespace {
// Mean L1 in decimetres over the masked points: pred and place (…, 3) in dm and m, mask (…).
torch::Tensor MaskedPointL1(const torch::Tensor& pred, const torch::Tensor& place,
                            const torch::Tensor& mask) {
  torch::Tensor err = (pred - 10.0 * place).abs().sum(-1) * mask;
  return err.sum() / (mask.sum().clamp_min(1) * 3.0);
}
}  // namespace

torch::Tensor GoalLoss(const torch::Tensor& pred, const torch::Tensor& goal,
                       const torch::Tensor& goal_mask) {
  MUVLA_CHECK(pred.dim() == 2 && pred.size(1) == 3 && goal.sizes() == pred.sizes() &&
                  goal_mask.dim() == 1 && goal_mask.size(0) == pred.size(0),
              "GoalLoss: pred and goal must be (B, 3) and goal_mask (B), got {}, {}, {}",
              model::Shape(pred), model::Shape(goal), model::Shape(goal_mask));
  return MaskedPointL1(pred, goal, goal_mask);
}

torch::Tensor ObjectLoss(const torch::Tensor& pred, const torch::Tensor& objects,
                         const torch::Tensor& mask) {
  MUVLA_CHECK(pred.dim() == 3 && pred.size(2) == 3 && objects.sizes() == pred.sizes() &&
                  mask.dim() == 2 && mask.size(0) == pred.size(0) && mask.size(1) == pred.size(1),
              "ObjectLoss: pred and objects must be (B, K, 3) and mask (B, K), got {}, {}, {}",
              model::Shape(pred), model::Shape(objects), model::Shape(mask));
  return MaskedPointL1(pred, objects, mask);
}

torch::Tensor HeatmapLoss(const torch::Tensor& log_probs, const torch::Tensor& uv,
                          const torch::Tensor& mask, double sigma) {
  MUVLA_CHECK(log_probs.dim() == 5 && uv.dim() == 4 && uv.size(3) == 2 && mask.dim() == 3 &&
                  uv.size(0) == log_probs.size(0) && uv.size(1) <= log_probs.size(2) &&
                  uv.size(2) <= log_probs.size(1) && mask.sizes() == uv.sizes().slice(0, 3),
              "HeatmapLoss: log_probs must be (B, N, C, h, w), uv (B, K, N', 2) and mask (B, K, N') "
              "with K <= C and N' <= N, got {}, {}, {}", model::Shape(log_probs), model::Shape(uv),
              model::Shape(mask));
  MUVLA_CHECK(sigma > 0, "HeatmapLoss: sigma {} must be > 0", sigma);
  const int64_t K = uv.size(1), N = uv.size(2), h = log_probs.size(3), w = log_probs.size(4);
  // (B, K, N, h·w): map k of image n, for k < K and n < N
  torch::Tensor lp = log_probs.slice(1, 0, N).slice(2, 0, K).transpose(1, 2).flatten(3).to(torch::kFloat32);
  // the cells of VlaOutput::keypoint_log_probs, as the soft-argmax reads them
  torch::Tensor dx = model::CellCentres(w, uv.options()).view({1, 1, 1, 1, w}) -
                     uv.select(3, 0).unsqueeze(-1).unsqueeze(-1);
  torch::Tensor dy = model::CellCentres(h, uv.options()).view({1, 1, 1, h, 1}) -
                     uv.select(3, 1).unsqueeze(-1).unsqueeze(-1);
  torch::Tensor log_q =
      torch::log_softmax((-(dx * dx + dy * dy) / (2.0 * sigma * sigma)).flatten(3), 3);
  torch::Tensor kl = (log_q.exp() * (log_q - lp)).sum(3) * mask;  // (B, K, N)
  return kl.sum() / mask.sum().clamp_min(1);
}

torch::Tensor CueLoss(const torch::Tensor& logits, const torch::Tensor& cue,
                      const torch::Tensor& mask, torch::Tensor* hits) {
  MUVLA_CHECK(logits.dim() == 2 && cue.dim() == 1 && mask.dim() == 1 &&
                  cue.size(0) == logits.size(0) && mask.size(0) == logits.size(0) &&
                  cue.scalar_type() == torch::kLong,
              "CueLoss: logits must be (B, C), cue (B) int64 and mask (B), got {}, {} {}, {}",
              model::Shape(logits), model::Shape(cue), c10::toString(cue.scalar_type()),
              model::Shape(mask));
  torch::Tensor lp = torch::log_softmax(logits.to(torch::kFloat32), 1);
  torch::Tensor nll = -lp.gather(1, cue.unsqueeze(1)).squeeze(1) * mask;
  if (hits) *hits = ((lp.argmax(1) == cue).to(mask.scalar_type()) * mask).detach();
  return nll.sum() / mask.sum().clamp_min(1);
}

namespace {

torch::Tensor ActionValue(const model::VlaOutput& out, const TrainBatch& batch, TermExtras& extras) {
  torch::Tensor mask = batch.mask;
  if (batch.weight.defined()) mask = mask * batch.weight.view({-1, 1});
  return MaskedActionLoss(out.actions, batch.target, mask, batch.squared_loss, &extras.per_sample,
                          batch.action_dims);
}

void ConfigureGoal(const model::ModelConfig& m, const TrainConfig& t, data::LoaderOptions&) {
  MUVLA_CHECK(m.goal_head, "train.goal_loss_weight = {} needs model.goal_head = true",
              t.goal_loss_weight);
}

torch::Tensor GoalValue(const model::VlaOutput& out, const TrainBatch& batch, TermExtras&) {
  MUVLA_CHECK(out.goal.defined(), "train.goal_loss_weight > 0 needs model.goal_head = true");
  MUVLA_CHECK(batch.goal.defined(), "train.goal_loss_weight > 0: the batch carries no goal");
  return GoalLoss(out.goal, batch.goal, batch.goal_mask);
}

void ConfigureHindsight(const model::ModelConfig& m, const TrainConfig& t,
                        data::LoaderOptions& lo) {
  MUVLA_CHECK(m.goal_head, "train.hindsight_loss_weight = {} needs model.goal_head = true",
              t.hindsight_loss_weight);
  lo.end_goal = true;
}

torch::Tensor HindsightValue(const model::VlaOutput& out, const TrainBatch& batch, TermExtras&) {
  MUVLA_CHECK(out.goal.defined(), "train.hindsight_loss_weight > 0 needs model.goal_head = true");
  MUVLA_CHECK(batch.end_goal.defined(),
              "train.hindsight_loss_weight > 0: the batch carries no end_goal");
  return GoalLoss(out.goal, batch.end_goal, batch.end_goal_mask);
}

void ConfigureObjects(const model::ModelConfig& m, const TrainConfig& t, data::LoaderOptions& lo) {
  MUVLA_CHECK(m.object_slots > 0, "train.object_loss_weight = {} needs model.object_slots > 0",
              t.object_loss_weight);
  lo.object_slots = m.object_slots;
}

torch::Tensor ObjectsValue(const model::VlaOutput& out, const TrainBatch& batch, TermExtras&) {
  MUVLA_CHECK(out.objects.defined(), "train.object_loss_weight > 0 needs model.object_slots > 0");
  MUVLA_CHECK(batch.objects.defined() && batch.objects.size(1) == out.objects.size(1),
              "train.object_loss_weight > 0: the batch carries {} object slots, the model {}",
              batch.objects.defined() ? batch.objects.size(1) : 0, out.objects.size(1));
  return ObjectLoss(out.objects, batch.objects, batch.objects_mask);
}

void ConfigureHeatmap(const model::ModelConfig& m, const TrainConfig& t, data::LoaderOptions& lo) {
  MUVLA_CHECK(m.object_slots > 0 && m.keypoints >= m.object_slots,
              "train.heatmap_loss_weight = {} needs model.object_slots > 0 and model.keypoints >= "
              "object_slots (map k learns object k), got object_slots {} and keypoints {}",
              t.heatmap_loss_weight, m.object_slots, m.keypoints);
  lo.object_slots = m.object_slots;
  lo.object_pixels = true;  // the loader names an episode without camera poses
}

torch::Tensor HeatmapValue(const model::VlaOutput& out, const TrainBatch& batch, TermExtras&) {
  MUVLA_CHECK(out.keypoint_log_probs.defined(),
              "train.heatmap_loss_weight > 0 needs model.keypoints > 0");
  MUVLA_CHECK(batch.object_uv.defined(), "train.heatmap_loss_weight > 0: the batch carries no "
              "object pixels (LoaderOptions::object_pixels)");
  return HeatmapLoss(out.keypoint_log_probs, batch.object_uv, batch.object_uv_mask,
                     batch.heatmap_sigma);
}

void ConfigureCue(const model::ModelConfig& m, const TrainConfig& t, data::LoaderOptions& lo) {
  MUVLA_CHECK(m.cue_classes > 0 || m.goal_pointer,
              "train.cue_loss_weight = {} needs model.cue_classes > 0 or model.goal_pointer = "
              "true (the cue logits)", t.cue_loss_weight);
  // the loader names an episode whose cue is not one of the classes
  lo.cue_classes = m.cue_classes > 0 ? m.cue_classes : m.object_slots;
  lo.cue_is_object = m.cue_classes == 0;  // the pointer's logits over the slots
}

torch::Tensor CueValue(const model::VlaOutput& out, const TrainBatch& batch, TermExtras& extras) {
  MUVLA_CHECK(out.cue_logits.defined(),
              "train.cue_loss_weight > 0 needs model.cue_classes > 0 or model.goal_pointer");
  MUVLA_CHECK(batch.cue.defined(), "train.cue_loss_weight > 0: the batch carries no cue "
              "(LoaderOptions::cue_classes)");
  return CueLoss(out.cue_logits, batch.cue, batch.cue_mask, &extras.cue_hits);
}

// What an episode must record for the terms that read the simulator (LossTermDef::recorded).
bool RecordsGoal(const data::Episode& ep) { return ep.info.count("goal_x") > 0; }
bool RecordsCue(const data::Episode& ep) { return ep.info.count("target") > 0; }
// the static places of the Remember* families or the per-step tracks of every MuJoCo task
bool RecordsObjects(const data::Episode& ep) {
  return ep.info.count("object0_x") > 0 || ep.has_object_tracks();
}
constexpr const char* kObjectPlaces = "object places (info.object0_x or per-step object tracks)";

}  // namespace

const std::vector<LossTermDef>& LossTerms() {
  static const std::vector<LossTermDef> terms = {
      {"action", "L1", "action_loss_weight", &TrainConfig::action_loss_weight,
       "actions; target, mask, weight (onset), action_dims", nullptr, nullptr, nullptr, nullptr,
       ActionValue},
      {"goal", "goal", "goal_loss_weight", &TrainConfig::goal_loss_weight,
       "goal (model.goal_head); goal, goal_mask", "answer", RecordsGoal, "a goal (info.goal_x)",
       ConfigureGoal, GoalValue},
      {"hindsight", "hind", "hindsight_loss_weight", &TrainConfig::hindsight_loss_weight,
       "goal (model.goal_head); end_goal, end_goal_mask", nullptr, nullptr, nullptr,
       ConfigureHindsight, HindsightValue},
      {"objects", "obj", "object_loss_weight", &TrainConfig::object_loss_weight,
       "objects (model.object_slots); objects, objects_mask", "perception", RecordsObjects,
       kObjectPlaces, ConfigureObjects, ObjectsValue},
      {"heatmap", "heat", "heatmap_loss_weight", &TrainConfig::heatmap_loss_weight,
       "keypoint_log_probs (model.keypoints); object_uv, object_uv_mask", "perception",
       RecordsObjects, kObjectPlaces, ConfigureHeatmap, HeatmapValue},
      {"cue", "cue-class", "cue_loss_weight", &TrainConfig::cue_loss_weight,
       "cue_logits (model.cue_classes or model.goal_pointer); cue, cue_mask", "answer", RecordsCue,
       "a cue (info.target)", ConfigureCue, CueValue},
  };
  return terms;
}

std::map<std::string, float> LossWeightsOf(const TrainConfig& config) {
  std::map<std::string, float> w;
  for (const LossTermDef& t : LossTerms()) w[t.name] = config.*(t.weight);
  return w;
}

Objective ComputeObjective(const model::VlaOutput& out, const TrainBatch& batch) {
  Objective o;
  for (const LossTermDef& t : LossTerms()) {
    const float w = batch.LossWeight(t.name);
    const bool always = std::string(t.name) == "action";
    if (!always && w <= 0) continue;
    torch::Tensor v = t.value(out, batch, o.extras);
    torch::Tensor weighted = w == 1.0f ? v : w * v;
    o.total = o.total.defined() ? o.total + weighted : weighted;
    o.terms.push_back({t.name, w, v.detach()});
  }
  return o;
}

nlohmann::json AuxiliarySignals(const nlohmann::json& train) {
  nlohmann::json aux = {{"perception", nlohmann::json::array()},
                        {"answer", nlohmann::json::array()}};
  for (const LossTermDef& t : LossTerms())
    if (t.privileged != nullptr && train.value(t.weight_key, 0.0) > 0)
      aux[t.privileged].push_back(t.weight_key);
  return aux;
}

}  // namespace muvla::train
