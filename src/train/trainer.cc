#include "train/trainer.h"

#include <algorithm>
#include <chrono>
#include <csignal>
#include <cstdio>
#include <filesystem>
#include <fstream>

#include <unistd.h>

#include <fmt/format.h>
#include <nlohmann/json.hpp>

#include "core/error.h"
#include "core/files.h"
#include "core/json_file.h"
#include "core/log.h"
#include "core/process.h"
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

torch::Tensor RecurrentStep::Term(const std::string& name) const {
  for (const LossValue& t : terms)
    if (t.name == name) return t.value;
  return {};
}

RecurrentStep ForwardStep(model::VlaImpl& model, const WriteRule& rule, const TrainBatch& batch,
                          torch::Tensor& memory) {
  RecurrentStep s;
  const int64_t B = batch.is_first.size(0);
  s.memory_in = model::ApplyReset(memory, batch.is_first, model.InitialMemory(B));
  model::VlaInput in = batch.input;
  in.memory = s.memory_in;
  model::VlaOutput out = model.forward(in);
  Objective o = ComputeObjective(out, batch);
  s.loss = o.total;
  s.terms = std::move(o.terms);
  s.per_sample = o.extras.per_sample;
  s.cue_hits = o.extras.cue_hits;
  s.actions = out.actions;
  memory = rule.Next(out.memory, s.memory_in);
  return s;
}

namespace {
// `name` is `entry` or inside the module `entry` ("head_goal2" covers "head_goal2.weight")
bool Covers(const std::string& entry, const std::string& name) {
  return name == entry || (name.size() > entry.size() && name.compare(0, entry.size(), entry) == 0 &&
                           name[entry.size()] == '.');
}
}  // namespace

std::vector<std::string> InitFrom(model::VlaImpl& model, const std::string& dir,
                                  const std::vector<std::string>& allow_fresh, bool lora) {
  const std::string path = dir + "/model.safetensors";
  const core::SafetensorsFile file = core::ReadSafetensors(path);
  for (const std::string& entry : allow_fresh) {
    bool any = false;
    for (const auto& p : model.named_parameters()) any = any || Covers(entry, p.key());
    MUVLA_CHECK(any, "train.init_fresh names '{}', which is no tensor or module of the model",
                entry);
  }
  model::LoadOptions lo;
  lo.allow_missing_lora = lora;
  std::vector<std::string> refused;
  for (const auto& p : model.named_parameters()) {
    const std::string& name = p.key();
    auto it = file.tensors.find(name);
    if (it == file.tensors.end()) {  // a module this condition adds to its init
      if (name.rfind("head_goal", 0) == 0 || name.rfind("head_obj", 0) == 0 ||
          name.rfind("head_cue", 0) == 0 || name.rfind("vision_norm", 0) == 0 ||
          name.rfind("kp_", 0) == 0 || name == "memory_init")
        lo.fresh_if_mismatched.push_back(name);
      continue;  // anything else missing: LoadModule names it
    }
    if (it->second.shape == p.value().sizes().vec()) continue;
    const bool allowed = name == "memory_init" ||
                         std::any_of(allow_fresh.begin(), allow_fresh.end(),
                                     [&](const std::string& e) { return Covers(e, name); });
    if (allowed)
      lo.fresh_if_mismatched.push_back(name);
    else
      refused.push_back(fmt::format("{} (file {}, model {})", name,
                                    model::ShapeStr(it->second.shape),
                                    model::ShapeStr(p.value().sizes().vec())));
  }
  MUVLA_CHECK(refused.empty(), "--init {}: {} tensor(s) have another shape in the init than in "
              "this model: {}. Loading would start them fresh and lose what the init learned. "
              "If that is intended, list them (or their modules) in train.init_fresh",
              path, refused.size(), fmt::join(refused, "; "));
  return model::LoadModule(model, file, path, lo);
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
    init_fresh_ = InitFrom(*model_, dir, config_.init_fresh, model_config_.lora_rank > 0);
    init_from_ = dir;
    LOG_INF("initialised weights from {}", dir);
    for (const std::string& f : init_fresh_) LOG_INF("  kept at its fresh initialisation: {}", f);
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
  for (const LossTermDef& t : LossTerms()) {  // each term with a weight: its data and model
    const float w = config_.*(t.weight);
    if (w <= 0) continue;
    if (t.recorded != nullptr)
      MUVLA_CHECK(std::any_of(pool_->episodes().begin(), pool_->episodes().end(), t.recorded),
                  "train.{} = {}: no episode in train.data records {}; recollect with a task "
                  "that does (docs/TASKS.md)", t.weight_key, w, t.info_what);
    if (t.configure != nullptr) t.configure(model_config_, config_, lo);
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

  double loss_sum = 0, step0_sum = 0;
  std::map<std::string, double> term_sums;
  double cue_hits[2] = {0, 0}, cue_count[2] = {0, 0};  // [0]: cue on screen, [1]: not
  std::map<std::string, std::pair<double, int>> by_phase;
  int batches = 0;
  const std::map<std::string, float> loss_weights = LossWeightsOf(config_);
  optimizer_->zero_grad();
  for (int micro = 0; micro < config_.grad_accum; ++micro) {
    torch::Tensor acc;
    for (int k = 0; k < window; ++k) {
      TrainBatch batch = MakeTrainBatch(loader_->Next(), tokenizer_, model_config_, device_);
      batch.action_dims = loss_dims_;
      batch.squared_loss = config_.loss == "mse";
      batch.heatmap_sigma = config_.heatmap_sigma;
      batch.loss_weights = loss_weights;
      RecurrentStep r = ForwardStep(*model_, *rule_, batch, memory_);
      acc = acc.defined() ? acc + r.loss / denom : r.loss / denom;
      loss_sum += r.loss.item<double>();
      for (const LossValue& t : r.terms) term_sums[t.name] += t.value.item<double>();
      step0_sum += MaskedL1(r.actions.slice(1, 0, 1), batch.target.slice(1, 0, 1),
                            batch.mask.slice(1, 0, 1), nullptr, batch.action_dims)
                       .item<double>();
      auto ps = r.per_sample.to(torch::kCPU);
      torch::Tensor hits, cue_mask;
      if (r.cue_hits.defined()) {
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
  for (const auto& [name, sum] : term_sums) m.terms[name] = sum / batches;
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
    for (const auto& [name, v] : m.terms) j["loss_" + name] = v;
    j["loss_step0"] = m.loss_step0;
    if (m.terms.count("cue") > 0) {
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
      // the weighted sum, then each term unweighted: the action L1 (its chunk step 0 and
      // its phases), then the auxiliary terms
      std::string terms = fmt::format(" | L1 {:.4f} step0 {:.4f}", m.terms["action"], m.loss_step0);
      for (const auto& [p, v] : m.loss_by_phase) terms += fmt::format(" {} {:.4f}", p, v);
      for (const LossTermDef& t : LossTerms()) {
        auto it = m.terms.find(t.name);
        if (it == m.terms.end() || std::string(t.name) == "action") continue;
        terms += fmt::format(" | {} {:.3f}", t.label, it->second);
        if (std::string(t.name) == "cue")
          terms += fmt::format(" ({:.0f}%, {:.0f}% unseen)", 100 * m.cue_accuracy,
                               100 * m.cue_accuracy_unseen);
      }
      progress.Update(m.step, fmt::format("loss {:.4f} (avg {:.4f}){} | gnorm {:.3f} lr {:.2e}",
                                          m.loss, loss_window / n_window, terms, m.grad_norm,
                                          m.lr));
      loss_window = 0;
      n_window = 0;
    }
    if (on_step) on_step(m);
    if (const int sig = StopRequested()) {
      if (lead) metrics.flush();
      const std::string dir = SaveCheckpoint();
      throw core::Interrupted(fmt::format("training stopped by signal {} after step {} of {}: "
                                          "checkpoint {} saved; --resume continues the run",
                                          sig, step_, end, dir),
                              sig);
    }
    if (config_.checkpoint_every > 0 && m.step % config_.checkpoint_every == 0 && m.step != end) {
      if (lead) metrics.flush();  // a checkpoint's steps are all logged (a resume keeps them)
      SaveCheckpoint();
    }
  }
  if (lead) progress.Finish();
  if (lead) metrics.flush();
  SaveCheckpoint();
}

int Trainer::StopRequested() {
  int sig = core::StopSignals::received();
  if (dp_) {  // every rank stops after the same step, or the checkpoint's barriers would hang
    torch::Tensor any = torch::tensor({sig != 0 ? 1.0f : 0.0f});
    dp_->AllReduceMean({any});
    if (any.item<float>() > 0 && sig == 0) sig = SIGTERM;
  }
  return sig;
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
  // a write that fails (disk full) leaves no half checkpoint behind; the previous one and
  // `latest` are untouched until the rename below
  struct RemoveUnlessRenamed {
    std::string path;
    bool renamed = false;
    ~RemoveUnlessRenamed() {
      std::error_code ec;
      if (!renamed) fs::remove_all(path, ec);
    }
  } guard{tmp};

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
  if (!init_from_.empty()) trainer["init"] = {{"from", init_from_}, {"fresh", init_fresh_}};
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
  guard.renamed = true;
  core::WriteFileAtomic(config_.out + "/latest", name + "\n");
  if (dp_) dp_->Barrier();
  LOG_INF("checkpoint {}", final_dir);
  return final_dir;
}

void Trainer::Resume(const std::string& path) {
  const std::string dir = ResolveCheckpoint(path);
  nlohmann::json config = core::ReadJsonFile(dir + "/config.json");
  const model::ModelConfig saved = model::ModelConfig::FromJson(config.at("model").dump(), dir + "/config.json (model)");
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
  if (trainer.contains("init") && trainer["init"].is_object()) {  // what the run started from
    init_from_ = trainer["init"].value("from", "");
    init_fresh_ = trainer["init"].value("fresh", std::vector<std::string>{});
  }
  const std::string rank_state = fmt::format("{}/loader_rank{}.txt", dir, rank());
  loader_->LoadState(core::FileExists(rank_state) ? core::ReadFile(rank_state)
                                                  : trainer.at("loader_state").get<std::string>());
  LOG_INF("resumed from {} at step {}", dir, step_);
}

namespace {
// The checkpoint name <path>/latest holds, trailing whitespace dropped.
std::string LatestName(const std::string& path) {
  std::string name = core::ReadFile(path + "/latest");
  while (!name.empty() && (name.back() == '\n' || name.back() == ' ')) name.pop_back();
  return name;
}
}  // namespace

std::string ResolveCheckpoint(const std::string& path) {
  if (core::FileExists(path + "/model.safetensors")) return path;
  if (core::FileExists(path + "/latest")) {
    const std::string name = LatestName(path);
    const std::string dir = path + "/" + name;
    MUVLA_CHECK(core::FileExists(dir + "/model.safetensors"), "{}/latest names '{}' but {} has no "
                "model.safetensors", path, name, dir);
    return dir;
  }
  MUVLA_FAIL("'{}' is neither a checkpoint directory (model.safetensors) nor a run directory "
             "(latest)", path);
}

std::string ResolveCheckpointOrEmpty(const std::string& path) {
  if (!core::FileExists(path + "/latest")) return "";
  const std::string name = LatestName(path);
  const std::string dir = path + "/" + name;
  return !name.empty() && core::FileExists(dir + "/model.safetensors") ? dir : "";
}

LoadedCheckpoint LoadCheckpoint(const std::string& path) {
  LoadedCheckpoint ck;
  ck.dir = ResolveCheckpoint(path);
  nlohmann::json config = core::ReadJsonFile(ck.dir + "/config.json");
  MUVLA_CHECK(config.contains("model") && config.contains("train"),
              "{}/config.json lacks the 'model' or 'train' section", ck.dir);
  ck.model_config = model::ModelConfig::FromJson(config["model"].dump(), ck.dir + "/config.json (model)");
  ck.train_config = TrainConfig::FromJson(config["train"].dump(), ck.dir + "/config.json (train)");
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
