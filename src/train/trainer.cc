#include "train/trainer.h"

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <filesystem>
#include <fstream>

#include <unistd.h>

#include <nlohmann/json.hpp>

#include "core/error.h"
#include "core/files.h"
#include "core/json_file.h"
#include "core/log.h"
#include "core/progress.h"
#include "core/safetensors.h"
#include "model/inputs.h"
#include "model/weights.h"
#include "train/checkpoint.h"

namespace muvla::train {

namespace fs = std::filesystem;

std::unique_ptr<WriteRule> MakeWriteRule(const std::string& name, int k, double alpha) {
  if (name == "tbptt") return std::make_unique<TbpttRule>(k);
  if (name == "ema") return std::make_unique<EmaRule>(alpha);
  MUVLA_FAIL("unknown write rule '{}' (valid: tbptt, ema)", name);
}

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

torch::Tensor LossActionDims(const data::NormStats& stats, torch::Device device) {
  const std::vector<bool> varying = stats.VaryingActionDims();
  torch::Tensor dims = torch::zeros({int64_t(varying.size())});
  for (size_t d = 0; d < varying.size(); ++d) dims[int64_t(d)] = varying[d] ? 1.0f : 0.0f;
  return dims.to(device);
}

model::VlaInput ToVlaInput(const data::StepBatch& b, const model::Tokenizer& tokenizer,
                           const model::ModelConfig& c, torch::Device device) {
  MUVLA_CHECK(b.num_cameras == c.num_cameras && b.image_size == c.image_size && b.chunk == c.chunk,
              "batch has {} cameras at {} px with chunk {}, the model expects {} at {} px, chunk {}",
              b.num_cameras, b.image_size, b.chunk, c.num_cameras, c.image_size, c.chunk);
  const int64_t B = b.batch, S = b.image_size;
  model::VlaInput in;
  torch::Tensor images = model::TensorFromBuffer(b.images, {B, b.num_cameras, 3, S, S});
  if (c.first_frame) {
    MUVLA_CHECK(!b.first_frame.empty(), "the model needs the first frame; enable it in the loader");
    images = torch::cat({images, model::TensorFromBuffer(b.first_frame, {B, 1, 3, S, S})}, 1);
  }
  in.images = images.to(device);
  in.proprio = model::TensorFromBuffer(b.proprio, {B, c.proprio_dim}).to(device);
  model::TextTensors text = model::EncodeTexts(tokenizer, b.instructions, c.max_text_tokens);
  in.text = text.ids.to(device);
  in.text_len = text.len.to(device);
  return in;
}

TrainBatch MakeTrainBatch(const data::StepBatch& b, const model::Tokenizer& tokenizer,
                          const model::ModelConfig& c, torch::Device device) {
  TrainBatch t;
  t.input = ToVlaInput(b, tokenizer, c, device);
  const int64_t B = b.batch, H = b.chunk;
  t.is_first = torch::from_blob(const_cast<uint8_t*>(b.is_first.data()), {B}, torch::kUInt8).clone();
  t.target = model::TensorFromBuffer(b.actions, {B, H, c.action_dim}).to(device);
  t.mask = model::TensorFromBuffer(b.action_mask, {B, H}).to(device);
  t.phases = b.phases;
  if (!b.goal.empty() || !b.goal_mask.empty() || !b.weight.empty()) {  // loaders fill all three
    MUVLA_CHECK(b.goal.size() == size_t(B) * 3 && b.goal_mask.size() == size_t(B) &&
                    b.weight.size() == size_t(B),
                "batch of {}: goal has {} values (want {}), goal_mask {} and weight {} (want {})", B,
                b.goal.size(), B * 3, b.goal_mask.size(), b.weight.size(), B);
    t.goal = model::TensorFromBuffer(b.goal, {B, 3}).to(device);
    t.goal_mask = model::TensorFromBuffer(b.goal_mask, {B}).to(device);
    t.weight = model::TensorFromBuffer(b.weight, {B}).to(device);
  }
  if (!b.objects.empty() || !b.objects_mask.empty()) {
    const int64_t K = int64_t(b.objects_mask.size()) / std::max<int64_t>(B, 1);
    MUVLA_CHECK(K > 0 && b.objects_mask.size() == size_t(B * K) &&
                    b.objects.size() == size_t(B * K * 3),
                "batch of {}: objects has {} values and objects_mask {} (want B × K × 3 and B × K)",
                B, b.objects.size(), b.objects_mask.size());
    t.objects = model::TensorFromBuffer(b.objects, {B, K, 3}).to(device);
    t.objects_mask = model::TensorFromBuffer(b.objects_mask, {B, K}).to(device);
    if (!b.object_uv.empty() || !b.object_uv_mask.empty()) {
      const int64_t N = b.num_cameras;
      MUVLA_CHECK(b.object_uv_mask.size() == size_t(B * K * N) &&
                      b.object_uv.size() == size_t(B * K * N * 2),
                  "batch of {}: object_uv has {} values and object_uv_mask {} (want B × K × N × 2 "
                  "and B × K × N, K = {}, N = {})", B, b.object_uv.size(), b.object_uv_mask.size(),
                  K, N);
      t.object_uv = model::TensorFromBuffer(b.object_uv, {B, K, N, 2}).to(device);
      t.object_uv_mask = model::TensorFromBuffer(b.object_uv_mask, {B, K, N}).to(device);
    }
  }
  if (!b.cue.empty() || !b.cue_mask.empty()) {
    MUVLA_CHECK(b.cue.size() == size_t(B) && b.cue_mask.size() == size_t(B),
                "batch of {}: cue has {} values and cue_mask {} (want {} each)", B, b.cue.size(),
                b.cue_mask.size(), B);
    t.cue = torch::from_blob(const_cast<int32_t*>(b.cue.data()), {B}, torch::kInt32)
                .to(torch::kLong)
                .to(device);
    t.cue_mask = model::TensorFromBuffer(b.cue_mask, {B}).to(device);
  }
  return t;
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

RecurrentStep ForwardStep(model::VlaImpl& model, const WriteRule& rule, const TrainBatch& batch,
                          torch::Tensor& memory) {
  RecurrentStep s;
  const int64_t B = batch.is_first.size(0);
  s.memory_in = model::ApplyReset(memory, batch.is_first, model.InitialMemory(B));
  model::VlaInput in = batch.input;
  in.memory = s.memory_in;
  model::VlaOutput out = model.forward(in);
  torch::Tensor mask = batch.mask;
  if (batch.weight.defined()) mask = mask * batch.weight.view({-1, 1});
  s.loss = MaskedActionLoss(out.actions, batch.target, mask, batch.squared_loss, &s.per_sample,
                            batch.action_dims);
  if (batch.action_loss_weight != 1) s.loss = batch.action_loss_weight * s.loss;
  if (batch.goal_loss_weight > 0) {
    MUVLA_CHECK(out.goal.defined(), "train.goal_loss_weight > 0 needs model.goal_head = true");
    MUVLA_CHECK(batch.goal.defined(), "train.goal_loss_weight > 0: the batch carries no goal");
    torch::Tensor g = GoalLoss(out.goal, batch.goal, batch.goal_mask);
    s.loss = s.loss + batch.goal_loss_weight * g;
    s.goal_loss = g.detach();
  }
  if (batch.object_loss_weight > 0) {
    MUVLA_CHECK(out.objects.defined(), "train.object_loss_weight > 0 needs model.object_slots > 0");
    MUVLA_CHECK(batch.objects.defined() && batch.objects.size(1) == out.objects.size(1),
                "train.object_loss_weight > 0: the batch carries {} object slots, the model {}",
                batch.objects.defined() ? batch.objects.size(1) : 0, out.objects.size(1));
    torch::Tensor o = ObjectLoss(out.objects, batch.objects, batch.objects_mask);
    s.loss = s.loss + batch.object_loss_weight * o;
    s.object_loss = o.detach();
  }
  if (batch.heatmap_loss_weight > 0) {
    MUVLA_CHECK(out.keypoint_log_probs.defined(),
                "train.heatmap_loss_weight > 0 needs model.keypoints > 0");
    MUVLA_CHECK(batch.object_uv.defined(), "train.heatmap_loss_weight > 0: the batch carries no "
                "object pixels (LoaderOptions::object_pixels)");
    torch::Tensor hm =
        HeatmapLoss(out.keypoint_log_probs, batch.object_uv, batch.object_uv_mask, batch.heatmap_sigma);
    s.loss = s.loss + batch.heatmap_loss_weight * hm;
    s.heatmap_loss = hm.detach();
  }
  if (batch.cue_loss_weight > 0) {
    MUVLA_CHECK(out.cue_logits.defined(),
                "train.cue_loss_weight > 0 needs model.cue_classes > 0 or model.goal_pointer");
    MUVLA_CHECK(batch.cue.defined(), "train.cue_loss_weight > 0: the batch carries no cue "
                "(LoaderOptions::cue_classes)");
    torch::Tensor q = CueLoss(out.cue_logits, batch.cue, batch.cue_mask, &s.cue_hits);
    s.loss = s.loss + batch.cue_loss_weight * q;
    s.cue_loss = q.detach();
  }
  s.actions = out.actions;
  memory = rule.Next(out.memory, s.memory_in);
  return s;
}

Trainer::Trainer(const model::ModelConfig& model_config, const TrainConfig& config,
                 std::shared_ptr<const data::EpisodePool> pool, const data::NormStats& stats,
                 const model::Tokenizer& tokenizer, std::unique_ptr<DataParallel> dp)
    : model_config_(model_config),
      config_(config),
      pool_(std::move(pool)),
      stats_(stats),
      tokenizer_(tokenizer),
      device_(model_config.device) {
  config_.Validate();
  torch::manual_seed(config_.seed);
  model_ = model::Vla(model_config_);
  if (!config_.init.empty()) {
    const std::string dir = ResolveCheckpoint(config_.init);
    model::LoadOptions lo;
    lo.allow_missing_lora = model_config_.lora_rank > 0;
    lo.fresh_if_mismatched = {"memory_init"};  // a base with another memory count (m = 0)
    for (const auto& p : model_->named_parameters())  // a base without the auxiliary heads,
                                                      // the vision norm or the keypoints
      if (p.key().rfind("head_goal", 0) == 0 || p.key().rfind("head_obj", 0) == 0 ||
          p.key().rfind("head_cue", 0) == 0 ||
          p.key().rfind("vision_norm", 0) == 0 || p.key().rfind("kp_", 0) == 0)
        lo.fresh_if_mismatched.push_back(p.key());
    const std::vector<std::string> fresh = model::LoadModule(*model_, dir + "/model.safetensors", lo);
    LOG_INF("initialised weights from {}", dir);
    for (const std::string& f : fresh) LOG_INF("  kept at its fresh initialisation: {}", f);
  }
  model_->to(device_, model_config_.dtype == "bfloat16" ? torch::kBFloat16 : torch::kFloat32);
  model_->ConfigureTrainable();
  model_->train();
  for (const auto& p : model_->named_parameters()) {
    if (!p.value().requires_grad()) continue;
    trainable_.push_back(p.value());
    trainable_names_.push_back(p.key());
  }
  torch::optim::AdamWOptions opt(config_.lr);
  opt.betas({config_.beta1, config_.beta2}).eps(config_.adam_eps).weight_decay(config_.weight_decay);
  optimizer_ = std::make_unique<torch::optim::AdamW>(trainable_, opt);
  rule_ = MakeWriteRule(config_.write_rule, config_.tbptt_k, config_.ema_alpha);
  dp_ = dp ? std::move(dp) : DataParallel::FromEnvironment();
  if (dp_) {
    std::vector<torch::Tensor> state;
    for (auto& [name, t] : model::NamedState(*model_)) state.push_back(t);
    dp_->Broadcast(state);
    LOG_INF("data parallel: rank {} of {}", dp_->rank(), dp_->world());
  }

  data::LoaderOptions lo;
  lo.batch = config_.batch;
  lo.chunk = model_config_.chunk;
  lo.seed = config_.seed;
  lo.rank = rank();
  lo.image.out_size = model_config_.image_size;
  lo.augment = config_.augment;
  lo.first_frame = model_config_.first_frame;
  lo.onset_weight = config_.onset_weight;
  lo.goal_until_onset = config_.goal_steps == "until_onset";
  auto records = [&](const char* key) {  // some episode of train.data has info.<key>
    return std::any_of(pool_->episodes().begin(), pool_->episodes().end(),
                       [&](const data::Episode& ep) { return ep.info.count(key) > 0; });
  };
  // an auxiliary loss `name` > 0 needs some episode of train.data to record info.<key>
  auto require = [&](const char* name, float weight, const char* key, const char* what) {
    if (weight <= 0) return;
    MUVLA_CHECK(records(key), "train.{} = {}: no episode in train.data records {} (info.{}); "
                "recollect with a task that does (docs/TASKS.md)", name, weight, what, key);
  };
  require("object_loss_weight", config_.object_loss_weight, "object0_x", "object places");
  require("heatmap_loss_weight", config_.heatmap_loss_weight, "object0_x", "object places");
  require("goal_loss_weight", config_.goal_loss_weight, "goal_x", "a goal");
  require("cue_loss_weight", config_.cue_loss_weight, "target", "a cue");
  if (config_.object_loss_weight > 0) {
    MUVLA_CHECK(model_config_.object_slots > 0,
                "train.object_loss_weight = {} needs model.object_slots > 0",
                config_.object_loss_weight);
    lo.object_slots = model_config_.object_slots;
  }
  if (config_.heatmap_loss_weight > 0) {
    MUVLA_CHECK(model_config_.object_slots > 0 && model_config_.keypoints >= model_config_.object_slots,
                "train.heatmap_loss_weight = {} needs model.object_slots > 0 and model.keypoints >= "
                "object_slots (map k learns object k), got object_slots {} and keypoints {}",
                config_.heatmap_loss_weight, model_config_.object_slots, model_config_.keypoints);
    lo.object_slots = model_config_.object_slots;
    lo.object_pixels = true;  // the loader names an episode without camera poses
  }
  MUVLA_CHECK(config_.goal_loss_weight <= 0 || model_config_.goal_head,
              "train.goal_loss_weight = {} needs model.goal_head = true", config_.goal_loss_weight);
  if (config_.cue_loss_weight > 0) {
    MUVLA_CHECK(model_config_.cue_classes > 0 || model_config_.goal_pointer,
                "train.cue_loss_weight = {} needs model.cue_classes > 0 or model.goal_pointer = "
                "true (the cue logits)", config_.cue_loss_weight);
    // the loader names an episode whose cue is not one of the classes
    lo.cue_classes = model_config_.cue_classes > 0 ? model_config_.cue_classes
                                                   : model_config_.object_slots;
    lo.cue_is_object = model_config_.cue_classes == 0;  // the pointer's logits over the slots
  }
  loader_ = config_.loader == "episodic" ? data::MakeEpisodicStreams(pool_, stats_, lo)
                                         : data::MakeShuffledSteps(pool_, stats_, lo);
  memory_ = model_->InitialMemory(config_.batch).detach().clone();
  if (config_.loss_dims == "varying") loss_dims_ = LossActionDims(stats_, device_);
}

StepMetrics Trainer::TrainStep() {
  auto t0 = std::chrono::steady_clock::now();
  StepMetrics m;
  const int window = rule_->window();
  const double denom = double(window) * config_.grad_accum;
  const double lr = LearningRate(config_, step_);
  for (auto& group : optimizer_->param_groups())
    static_cast<torch::optim::AdamWOptions&>(group.options()).lr(lr);

  double loss_sum = 0, step0_sum = 0, goal_sum = 0, object_sum = 0, heatmap_sum = 0;
  double cue_sum = 0;
  double cue_hits[2] = {0, 0}, cue_count[2] = {0, 0};  // [0]: cue on screen, [1]: not
  std::map<std::string, std::pair<double, int>> by_phase;
  int batches = 0;
  optimizer_->zero_grad();
  for (int micro = 0; micro < config_.grad_accum; ++micro) {
    torch::Tensor acc;
    for (int k = 0; k < window; ++k) {
      TrainBatch batch = MakeTrainBatch(loader_->Next(), tokenizer_, model_config_, device_);
      batch.action_dims = loss_dims_;
      batch.squared_loss = config_.loss == "mse";
      batch.goal_loss_weight = config_.goal_loss_weight;
      batch.object_loss_weight = config_.object_loss_weight;
      batch.heatmap_loss_weight = config_.heatmap_loss_weight;
      batch.heatmap_sigma = config_.heatmap_sigma;
      batch.cue_loss_weight = config_.cue_loss_weight;
      batch.action_loss_weight = config_.action_loss_weight;
      RecurrentStep r = ForwardStep(*model_, *rule_, batch, memory_);
      acc = acc.defined() ? acc + r.loss / denom : r.loss / denom;
      loss_sum += r.loss.item<double>();
      if (r.goal_loss.defined()) goal_sum += r.goal_loss.item<double>();
      if (r.object_loss.defined()) object_sum += r.object_loss.item<double>();
      if (r.heatmap_loss.defined()) heatmap_sum += r.heatmap_loss.item<double>();
      if (r.cue_loss.defined()) cue_sum += r.cue_loss.item<double>();
      step0_sum += MaskedL1(r.actions.slice(1, 0, 1), batch.target.slice(1, 0, 1),
                            batch.mask.slice(1, 0, 1), nullptr, batch.action_dims)
                       .item<double>();
      auto ps = r.per_sample.to(torch::kCPU);
      torch::Tensor hits, cue_mask;
      if (r.cue_loss.defined()) {
        hits = r.cue_hits.to(torch::kCPU);
        cue_mask = batch.cue_mask.to(torch::kCPU);
      }
      for (size_t b = 0; b < batch.phases.size(); ++b) {
        auto& e = by_phase[batch.phases[b]];
        e.first += ps[int64_t(b)].item<double>();
        e.second += 1;
        if (!hits.defined()) continue;
        const int unseen = batch.phases[b] == "cue" ? 0 : 1;
        cue_hits[unseen] += hits[int64_t(b)].item<double>();
        cue_count[unseen] += cue_mask[int64_t(b)].item<double>();
      }
      ++batches;
    }
    acc.backward();
    memory_ = memory_.detach();
  }
  if (dp_) {
    std::vector<torch::Tensor> grads;
    for (auto& p : trainable_) {
      if (!p.grad().defined()) p.mutable_grad() = torch::zeros_like(p);
      grads.push_back(p.grad());
    }
    dp_->AllReduceMean(grads);
  }
  if (config_.grad_clip > 0) {
    m.grad_norm = torch::nn::utils::clip_grad_norm_(trainable_, config_.grad_clip);
  } else {
    double sq = 0;
    for (const auto& p : trainable_)
      if (p.grad().defined()) sq += p.grad().pow(2).sum().item<double>();
    m.grad_norm = std::sqrt(sq);
  }
  optimizer_->step();
  ++step_;
  m.step = step_;
  m.loss = loss_sum / batches;
  m.loss_step0 = step0_sum / batches;
  m.loss_goal = goal_sum / batches;
  m.loss_objects = object_sum / batches;
  m.loss_heatmap = heatmap_sum / batches;
  m.loss_cue = cue_sum / batches;
  const double all_hits = cue_hits[0] + cue_hits[1], all_count = cue_count[0] + cue_count[1];
  m.cue_accuracy = all_count > 0 ? all_hits / all_count : 0.0;
  m.cue_accuracy_unseen = cue_count[1] > 0 ? cue_hits[1] / cue_count[1] : 0.0;
  for (const auto& [phase, e] : by_phase) m.loss_by_phase[phase] = e.first / e.second;
  m.lr = lr;
  m.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  return m;
}

void Trainer::Run(int64_t max_steps, const std::function<void(const StepMetrics&)>& on_step) {
  core::MakeDirs(config_.out);
  const int64_t end = max_steps > 0 ? std::min(config_.steps, step_ + max_steps) : config_.steps;
  const bool lead = rank() == 0;  // rank 0 alone writes metrics and shows progress
  std::ofstream metrics;
  if (lead) metrics.open(config_.out + "/metrics.jsonl", std::ios::app);
  core::Progress progress(world() > 1 ? "train[rank 0]" : "train", end, 2.0, /*first=*/step_);
  double loss_window = 0;
  int64_t n_window = 0;
  while (step_ < end) {
    StepMetrics m = TrainStep();
    loss_window += m.loss;
    ++n_window;
    nlohmann::json j;
    j["step"] = m.step;
    j["loss"] = m.loss;
    j["loss_step0"] = m.loss_step0;
    if (config_.goal_loss_weight > 0) j["loss_goal"] = m.loss_goal;
    if (config_.object_loss_weight > 0) j["loss_objects"] = m.loss_objects;
    if (config_.heatmap_loss_weight > 0) j["loss_heatmap"] = m.loss_heatmap;
    if (config_.cue_loss_weight > 0) {
      j["loss_cue"] = m.loss_cue;
      j["cue_accuracy"] = m.cue_accuracy;
      j["cue_accuracy_unseen"] = m.cue_accuracy_unseen;
    }
    j["loss_by_phase"] = m.loss_by_phase;
    j["grad_norm"] = m.grad_norm;
    j["lr"] = m.lr;
    j["seconds"] = m.seconds;
    if (lead) metrics << j.dump() << "\n";
    if (lead && (m.step % config_.log_every == 0 || m.step == end)) {
      metrics.flush();
      std::string phases;
      for (const auto& [p, v] : m.loss_by_phase) phases += fmt::format(" {} {:.4f}", p, v);
      if (config_.goal_loss_weight > 0) phases += fmt::format(" goal {:.3f}", m.loss_goal);
      if (config_.object_loss_weight > 0) phases += fmt::format(" obj {:.3f}", m.loss_objects);
      if (config_.heatmap_loss_weight > 0) phases += fmt::format(" heat {:.3f}", m.loss_heatmap);
      if (config_.cue_loss_weight > 0)
        phases += fmt::format(" cue-class {:.3f} ({:.0f}%, {:.0f}% unseen)", m.loss_cue,
                              100 * m.cue_accuracy, 100 * m.cue_accuracy_unseen);
      progress.Update(m.step, fmt::format("loss {:.4f} (avg {:.4f}) step0 {:.4f}{} gnorm {:.3f} lr {:.2e}",
                                          m.loss, loss_window / n_window, m.loss_step0, phases,
                                          m.grad_norm, m.lr));
      loss_window = 0;
      n_window = 0;
    }
    if (on_step) on_step(m);
    if (config_.checkpoint_every > 0 && m.step % config_.checkpoint_every == 0 && m.step != end)
      SaveCheckpoint();
  }
  if (lead) progress.Finish();
  SaveCheckpoint();
}

std::string Trainer::SaveCheckpoint() {
  core::MakeDirs(config_.out);
  const std::string name = fmt::format("step-{:06d}", step_);
  const std::string final_dir = config_.out + "/" + name;
  if (dp_) {
    // every rank hands rank 0 its loader state; rank 0 alone writes the checkpoint
    const std::string mine = fmt::format("{}/.{}.loader-rank{}", config_.out, name, rank());
    core::WriteFileAtomic(mine, loader_->SaveState());
    dp_->Barrier();
    if (rank() != 0) {
      dp_->Barrier();
      return final_dir;
    }
  }
  const std::string tmp = final_dir + ".tmp." + std::to_string(getpid());
  fs::remove_all(tmp);
  core::MakeDirs(tmp);

  std::map<std::string, std::string> meta = {{"format", kCheckpointFormat},
                                             {"format_version", std::to_string(kCheckpointVersion)},
                                             {"step", std::to_string(step_)}};
  model::SaveModule(*model_, tmp + "/model.safetensors", meta);

  // optimizer: AdamW per-parameter state, keyed by parameter name
  core::SafetensorsFile opt;
  opt.metadata = meta;
  auto& state = optimizer_->state();
  for (size_t i = 0; i < trainable_.size(); ++i) {
    auto it = state.find(c10::guts::to_string(trainable_[i].unsafeGetTensorImpl()));
    if (it == state.end()) continue;
    auto& s = static_cast<torch::optim::AdamWParamState&>(*it->second);
    opt.tensors[trainable_names_[i] + ".exp_avg"] = model::ToTensorData(s.exp_avg());
    opt.tensors[trainable_names_[i] + ".exp_avg_sq"] = model::ToTensorData(s.exp_avg_sq());
    opt.tensors[trainable_names_[i] + ".step"] = model::ToTensorData(torch::tensor({s.step()}, torch::kLong));
  }
  core::WriteSafetensors(tmp + "/optimizer.safetensors", opt);

  core::SafetensorsFile st;
  st.metadata = meta;
  st.tensors["memory"] = model::ToTensorData(memory_);
  core::WriteSafetensors(tmp + "/state.safetensors", st);

  nlohmann::json trainer;
  trainer["format"] = kCheckpointFormat;
  trainer["format_version"] = kCheckpointVersion;
  trainer["step"] = step_;
  trainer["loader_state"] = loader_->SaveState();
  core::WriteFileAtomic(tmp + "/trainer.json", trainer.dump(2));
  nlohmann::json config;
  config["model"] = nlohmann::json::parse(model_config_.ToJson());
  config["train"] = nlohmann::json::parse(config_.ToJson());
  core::WriteFileAtomic(tmp + "/config.json", config.dump(2));
  core::WriteFileAtomic(tmp + "/stats.json", stats_.ToJson());
  core::WriteFileAtomic(tmp + "/tokenizer.json", tokenizer_.ToJson());
  for (int r = 0; dp_ && r < world(); ++r)
    fs::rename(fmt::format("{}/.{}.loader-rank{}", config_.out, name, r),
               fmt::format("{}/loader_rank{}.txt", tmp, r));

  fs::remove_all(final_dir);
  fs::rename(tmp, final_dir);
  core::WriteFileAtomic(config_.out + "/latest", name + "\n");
  if (dp_) dp_->Barrier();
  LOG_INF("checkpoint {}", final_dir);
  return final_dir;
}

void Trainer::Resume(const std::string& path) {
  const std::string dir = ResolveCheckpoint(path);
  nlohmann::json config = core::ReadJsonFile(dir + "/config.json");
  const model::ModelConfig saved = model::ModelConfig::FromJson(config.at("model").dump(), dir + "/config.json");
  MUVLA_CHECK(saved.ToJson() == model_config_.ToJson(),
              "{}: the checkpoint's model config differs from this run's:\n{}\nvs\n{}", dir,
              saved.ToJson(), model_config_.ToJson());
  model::LoadModule(*model_, dir + "/model.safetensors");

  const core::SafetensorsFile opt = core::ReadSafetensors(dir + "/optimizer.safetensors");
  auto& state = optimizer_->state();
  for (size_t i = 0; i < trainable_.size(); ++i) {
    const std::string& n = trainable_names_[i];
    if (!opt.has(n + ".exp_avg")) continue;
    auto s = std::make_unique<torch::optim::AdamWParamState>();
    torch::Tensor ea = model::FromTensorData(opt.at(n + ".exp_avg"));
    MUVLA_CHECK(ea.sizes() == trainable_[i].sizes(), "{}/optimizer.safetensors: '{}.exp_avg' has the "
                "wrong shape", dir, n);
    s->exp_avg(ea.to(trainable_[i].options()));
    s->exp_avg_sq(model::FromTensorData(opt.at(n + ".exp_avg_sq")).to(trainable_[i].options()));
    s->step(model::FromTensorData(opt.at(n + ".step")).item<int64_t>());
    state[c10::guts::to_string(trainable_[i].unsafeGetTensorImpl())] = std::move(s);
  }
  const core::SafetensorsFile st = core::ReadSafetensors(dir + "/state.safetensors");
  torch::Tensor mem = model::FromTensorData(st.at("memory"));
  MUVLA_CHECK(mem.sizes() == memory_.sizes(), "{}/state.safetensors: memory has shape {} but this run "
              "needs {} (batch or memory size changed?)", dir, c10::str(mem.sizes()), c10::str(memory_.sizes()));
  memory_ = mem.to(memory_.options());
  nlohmann::json trainer = core::ReadJsonFile(dir + "/trainer.json");
  step_ = trainer.at("step").get<int64_t>();
  const std::string rank_state = fmt::format("{}/loader_rank{}.txt", dir, rank());
  loader_->LoadState(core::FileExists(rank_state) ? core::ReadFile(rank_state)
                                                  : trainer.at("loader_state").get<std::string>());
  LOG_INF("resumed from {} at step {}", dir, step_);
}

std::string ResolveCheckpoint(const std::string& path) {
  if (core::FileExists(path + "/model.safetensors")) return path;
  if (core::FileExists(path + "/latest")) {
    std::string name = core::ReadFile(path + "/latest");
    while (!name.empty() && (name.back() == '\n' || name.back() == ' ')) name.pop_back();
    const std::string dir = path + "/" + name;
    MUVLA_CHECK(core::FileExists(dir + "/model.safetensors"), "{}/latest names '{}' but {} has no "
                "model.safetensors", path, name, dir);
    return dir;
  }
  MUVLA_FAIL("'{}' is neither a checkpoint directory (model.safetensors) nor a run directory "
             "(latest)", path);
}

LoadedCheckpoint LoadCheckpoint(const std::string& path) {
  LoadedCheckpoint ck;
  ck.dir = ResolveCheckpoint(path);
  nlohmann::json config = core::ReadJsonFile(ck.dir + "/config.json");
  MUVLA_CHECK(config.contains("model") && config.contains("train"),
              "{}/config.json lacks the 'model' or 'train' section", ck.dir);
  ck.model_config = model::ModelConfig::FromJson(config["model"].dump(), ck.dir + "/config.json");
  ck.train_config = TrainConfig::FromJson(config["train"].dump(), ck.dir + "/config.json");
  ck.stats = data::NormStats::FromJson(core::ReadFile(ck.dir + "/stats.json"), ck.dir + "/stats.json");
  ck.tokenizer = model::Tokenizer::FromJson(core::ReadFile(ck.dir + "/tokenizer.json"),
                                            ck.dir + "/tokenizer.json");
  const core::SafetensorsFile weights = core::ReadSafetensors(ck.dir + "/model.safetensors");
  auto fmt_it = weights.metadata.find("format");
  MUVLA_CHECK(fmt_it != weights.metadata.end() && fmt_it->second == kCheckpointFormat,
              "{}/model.safetensors is not a muvla checkpoint (metadata 'format' missing)", ck.dir);
  ck.model = model::Vla(ck.model_config);
  model::LoadModule(*ck.model, weights, ck.dir + "/model.safetensors");
  ck.model->to(torch::Device(ck.model_config.device),
               ck.model_config.dtype == "bfloat16" ? torch::kBFloat16 : torch::kFloat32);
  ck.model->eval();
  ck.step = std::stoll(weights.metadata.count("step") ? weights.metadata.at("step") : "0");
  ck.weights_sha256 = core::Sha256File(ck.dir + "/model.safetensors");
  return ck;
}

}  // namespace muvla::train
