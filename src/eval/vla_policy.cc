#include "eval/vla_policy.h"

#include <algorithm>
#include <cmath>
#include <filesystem>

#include <fmt/format.h>

#include "core/error.h"
#include "core/files.h"
#include "core/json_file.h"
#include "data/augment.h"
#include "model/inputs.h"

namespace muvla::eval {

VlaPolicy::VlaPolicy(std::shared_ptr<train::LoadedCheckpoint> checkpoint,
                     const VlaPolicyOptions& options)
    : ck_(std::move(checkpoint)), options_(options) {
  MUVLA_CHECK(options_.chunk_exec >= 1 && options_.chunk_exec <= ck_->model_config.chunk,
              "VlaPolicy: chunk_exec must be in [1, {}] (the model's chunk), got {}",
              ck_->model_config.chunk, options_.chunk_exec);
  ck_->model->set_hard_goal(options_.hard_goal);
  if (!options_.compute.empty()) {
    ck_->model->set_compute(options_.compute);
    ck_->model_config.compute = options_.compute;
  }
}

std::string VlaPolicy::name() const {
  const std::string& compute = ck_->model->config().compute;
  return "vla:" + ck_->dir + (options_.hard_goal ? " (hard goal)" : "") +
         (compute != "float32" ? " (" + compute + " products)" : "");
}

void VlaPolicy::Reset(int num_envs) {
  torch::NoGradGuard g;
  memory_ = ck_->model->InitialMemory(num_envs).clone();
  queues_.assign(size_t(num_envs), {});
  first_frames_.assign(size_t(num_envs), {});
}

void VlaPolicy::BeginEpisode(int env) {
  MUVLA_CHECK(env >= 0 && env < int(queues_.size()), "VlaPolicy: env {} out of range [0, {})",
              env, queues_.size());
  torch::NoGradGuard g;
  memory_[env].copy_(ck_->model->InitialMemory(1)[0]);
  queues_[size_t(env)].clear();
  first_frames_[size_t(env)].clear();
}

std::vector<core::Action> VlaPolicy::Act(const std::vector<PolicyInput>& inputs) {
  const model::ModelConfig& c = ck_->model_config;
  const int S = c.image_size, plane = 3 * S * S;
  data::ImageTransform transform;
  transform.out_size = S;

  // 1. environments whose queue is empty are queried together in one forward
  std::vector<size_t> query;
  for (size_t i = 0; i < inputs.size(); ++i) {
    const int env = inputs[i].env;
    MUVLA_CHECK(env >= 0 && env < int(queues_.size()), "VlaPolicy: env {} out of range", env);
    const core::Observation& obs = *inputs[i].observation;
    if (c.first_frame && first_frames_[size_t(env)].empty()) {
      const core::Image& base = obs.cameras.at(0).second;
      first_frames_[size_t(env)].resize(size_t(plane));
      data::TransformImage(base.pixels.data(), base.height, base.width, transform, nullptr,
                           first_frames_[size_t(env)].data());
    }
    if (queues_[size_t(env)].empty()) query.push_back(i);
  }
  if (!query.empty()) {
    // inference mode: no version counters or view tracking on the forward's tensors (~5 % of
    // a batch-1 query, docs/PERFORMANCE.md); memory_ stays a normal tensor
    const c10::InferenceMode inference;
    const int64_t B = int64_t(query.size());
    std::vector<float> images(size_t(B) * c.num_images() * plane);
    std::vector<float> proprio(size_t(B) * c.proprio_dim);
    std::vector<std::string> texts;
    std::vector<int64_t> envs;
    for (int64_t b = 0; b < B; ++b) {
      const PolicyInput& in = inputs[query[size_t(b)]];
      const core::Observation& obs = *in.observation;
      MUVLA_CHECK(int(obs.cameras.size()) == c.num_cameras,
                  "VlaPolicy: the model expects {} cameras, the observation has {}", c.num_cameras,
                  obs.cameras.size());
      for (int cam = 0; cam < c.num_cameras; ++cam) {
        const core::Image& img = obs.cameras[size_t(cam)].second;
        data::TransformImage(img.pixels.data(), img.height, img.width, transform, nullptr,
                             &images[(size_t(b) * c.num_images() + cam) * plane]);
      }
      if (c.first_frame)
        std::copy(first_frames_[size_t(in.env)].begin(), first_frames_[size_t(in.env)].end(),
                  &images[(size_t(b) * c.num_images() + c.num_cameras) * plane]);
      ck_->stats.NormalizeProprio(obs.proprio.data(), &proprio[size_t(b) * c.proprio_dim]);
      texts.push_back(obs.instruction);
      envs.push_back(in.env);
    }
    torch::Device device(c.device);
    model::VlaInput vin;
    vin.images = model::TensorFromBuffer(images, {B, c.num_images(), 3, S, S}).to(device);
    vin.proprio = model::TensorFromBuffer(proprio, {B, c.proprio_dim}).to(device);
    model::TextTensors text = model::EncodeTexts(ck_->tokenizer, texts, c.max_text_tokens);
    vin.text = text.ids.to(device);
    vin.text_len = text.len.to(device);
    torch::Tensor idx = torch::tensor(envs, torch::kLong).to(device);
    torch::Tensor mem_in = memory_.index_select(0, idx);
    vin.memory = mem_in;
    model::VlaOutput out = ck_->model->forward(vin);
    torch::Tensor next = out.memory;
    if (ck_->train_config.write_rule == "ema") {
      const double a = ck_->train_config.ema_alpha;
      next = a * out.memory + (1.0 - a) * mem_in;
    }
    memory_.index_copy_(0, idx, next.to(memory_.scalar_type()));
    torch::Tensor actions = out.actions.to(torch::kCPU).contiguous();  // (B, H, A)
    auto acc = actions.accessor<float, 3>();
    for (int64_t b = 0; b < B; ++b) {
      auto& q = queues_[size_t(envs[size_t(b)])];
      for (int h = 0; h < options_.chunk_exec; ++h) {
        float norm[core::kActionDim], raw[core::kActionDim];
        for (int a = 0; a < core::kActionDim; ++a) norm[a] = acc[b][h][a];
        ck_->stats.UnnormalizeAction(norm, raw);
        core::Action act;
        for (int a = 0; a < core::kActionDim; ++a) act[a] = std::clamp(raw[a], -1.0f, 1.0f);
        q.push_back(act);
      }
    }
  }
  // 2. every env pops its next action
  std::vector<core::Action> result;
  result.reserve(inputs.size());
  for (const PolicyInput& in : inputs) {
    auto& q = queues_[size_t(in.env)];
    result.push_back(q.front());
    q.pop_front();
  }
  return result;
}

VlaPolicyState VlaPolicy::State() const {
  VlaPolicyState s;
  s.memory = memory_.to(torch::kCPU).to(torch::kFloat32).clone();
  for (const auto& q : queues_) s.queued.emplace_back(q.begin(), q.end());
  s.first_frames = first_frames_;
  return s;
}

void VlaPolicy::SetState(const VlaPolicyState& s) {
  const int64_t n = int64_t(queues_.size());
  const model::ModelConfig& c = ck_->model_config;
  MUVLA_CHECK(s.memory.defined() && s.memory.sizes() == memory_.sizes(),
              "VlaPolicy state: memory of shape {} for {} environments, the policy's is {}",
              s.memory.defined() ? c10::str(s.memory.sizes()) : "(none)", n,
              c10::str(memory_.sizes()));
  MUVLA_CHECK(int64_t(s.queued.size()) == n && int64_t(s.first_frames.size()) == n,
              "VlaPolicy state: {} queues and {} first frames for {} environments", s.queued.size(),
              s.first_frames.size(), n);
  const size_t plane = size_t(3) * c.image_size * c.image_size;
  for (int64_t e = 0; e < n; ++e) {
    MUVLA_CHECK(int(s.queued[size_t(e)].size()) < options_.chunk_exec,
                "VlaPolicy state: env {} has {} queued actions; at most {} (chunk_exec - 1)", e,
                s.queued[size_t(e)].size(), options_.chunk_exec - 1);
    const size_t ff = s.first_frames[size_t(e)].size();
    MUVLA_CHECK(ff == 0 || (c.first_frame && ff == plane),
                "VlaPolicy state: env {}'s first frame has {} values; {}", e, ff,
                c.first_frame ? fmt::format("0 or {} (3×{}×{})", plane, c.image_size, c.image_size)
                              : std::string("the model keeps none"));
    for (const core::Action& a : s.queued[size_t(e)])
      for (float v : a)
        MUVLA_CHECK(std::isfinite(v) && v >= -1 && v <= 1,
                    "VlaPolicy state: env {} has a queued action value {} (not in [-1, 1])", e, v);
  }
  MUVLA_CHECK(torch::isfinite(s.memory).all().item<bool>(),
              "VlaPolicy state: the memory holds NaN or Inf");
  memory_ = s.memory.to(memory_.device()).to(memory_.scalar_type()).clone();
  for (int64_t e = 0; e < n; ++e)
    queues_[size_t(e)].assign(s.queued[size_t(e)].begin(), s.queued[size_t(e)].end());
  first_frames_ = s.first_frames;
}

std::unique_ptr<VlaPolicy> LoadVlaPolicy(const std::string& path, const VlaPolicyOptions& options) {
  auto ck = std::make_shared<train::LoadedCheckpoint>(train::LoadCheckpoint(path));
  return std::make_unique<VlaPolicy>(std::move(ck), options);
}

void DescribeCheckpoint(const VlaPolicy& policy, const std::string& path, BenchmarkConfig* config) {
  const train::LoadedCheckpoint& ck = policy.checkpoint();
  config->checkpoint = CheckpointJson(ck, path);
  config->config = CheckpointConfigJson(ck);
  config->run_config = CheckpointRunConfigJson(ck);
  config->training_cost = CheckpointTrainingCostJson(ck);
  if (config->condition.empty() && config->run_config.is_object())
    config->condition = config->run_config.value("name", "");
  config->chunk = policy.options().chunk_exec;
  config->eval_mode = config->chunk > 1 ? "chunk" : "receding";
}

nlohmann::json CheckpointJson(const train::LoadedCheckpoint& checkpoint, const std::string& path) {
  nlohmann::json j;
  j["path"] = path;
  j["dir"] = checkpoint.dir;
  j["step"] = checkpoint.step;
  j["weights_sha256"] = checkpoint.weights_sha256;
  return j;
}

nlohmann::json CheckpointConfigJson(const train::LoadedCheckpoint& checkpoint) {
  const std::string file = checkpoint.dir + "/config.json";
  try {
    return nlohmann::json::parse(core::ReadFile(file));
  } catch (const nlohmann::json::exception& e) {
    MUVLA_FAIL("{}: not valid JSON: {}", file, e.what());
  }
}

namespace {

// A JSON file of the training run directory (the checkpoint's parent), or null when absent.
// `name` of the run that `checkpoint` belongs to: beside the weights in a released run (which is
// its own run directory), else in the run directory above the step folder.
nlohmann::json RunDirJson(const train::LoadedCheckpoint& checkpoint, const std::string& name) {
  std::string file = (std::filesystem::path(checkpoint.dir) / name).string();
  if (!core::FileExists(file))
    file = (std::filesystem::path(checkpoint.dir).parent_path() / name).string();
  if (!core::FileExists(file)) return nullptr;
  return core::ReadJsonFile(file);
}

}  // namespace

nlohmann::json CheckpointRunConfigJson(const train::LoadedCheckpoint& checkpoint) {
  return RunDirJson(checkpoint, "run_config.json");
}

nlohmann::json CheckpointTrainingCostJson(const train::LoadedCheckpoint& checkpoint) {
  return RunDirJson(checkpoint, "cost.json");
}

}  // namespace muvla::eval
