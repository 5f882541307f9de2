// model_reference_case: one TBPTT window of muvla's model, written out for the PyTorch mirror
// (python/muvla/torch_mirror.py) to check against (test_torch_mirror.py) and race
// (bench/race_pytorch.py).
//
//   model_reference_case --out DIR [--checkpoint RUN] [--batch 16] [--window 2] [--seed 7]
//                        [--time ROUNDS --threads T]
//
// Without --checkpoint the model is the default ModelConfig, freshly initialised from --seed;
// with it, a trained run's model and its loss weights (every term its recipe used). The inputs
// are random but shaped like real batches: prompts of different lengths, episode starts inside
// the window, masked chunk steps, per-sample weights, constant action dimensions, and for the
// auxiliary terms goals, object places, object pixels and cues, each partly masked.
//
// DIR/config.json      {"model": ModelConfig, "loss_weights": {...}, "heatmap_sigma", "window"}
// DIR/model.safetensors the weights (the names of the C++ module)
// DIR/case.safetensors  inputs "memory" (the carried state), "action_dims",
//                       "step<k>.<field>" per batch of the window (the TrainBatch fields);
//                       outputs "step<k>.out.<name>" (the VlaOutput tensors), "step<k>.loss",
//                       "step<k>.term.<name>", "window_loss" (Σ_k loss_k / K) and
//                       "grad.<param>" (its gradient after the window's backward)
// With --time ROUNDS (after the case is written, on --threads intra-op threads): the median
// over ROUNDS of one optimizer step (the window's forwards, backward, AdamW) and of a
// receding-horizon query at batch 1 (no grad; in --query-dtype, the model converted after the
// steps, with the largest deviation of its actions from float32's over a 20-query episode), on
// the same model and inputs, in DIR/timing.json.
#include <algorithm>
#include <chrono>
#include <cstdio>
#include <string>
#include <vector>

#include <CLI/CLI.hpp>
#include <nlohmann/json.hpp>

#include "core/error.h"
#include "core/files.h"
#include "core/process.h"
#include "model/weights.h"
#include "train/checkpoint.h"
#include "train/loss_terms.h"
#include "train/trainer.h"
#include "train/write_rule.h"

namespace {

using muvla::model::ModelConfig;
using muvla::train::TrainBatch;

// A batch shaped like the loader's, every field the terms with a weight > 0 read.
TrainBatch RandomBatch(const ModelConfig& c, int64_t B, int64_t T, bool first_batch) {
  TrainBatch b;
  b.input.images = torch::rand({B, c.num_images(), 3, c.image_size, c.image_size});
  b.input.proprio = torch::randn({B, c.proprio_dim});
  b.input.text = torch::randint(4, c.vocab_size, {B, T}, torch::kLong);
  b.input.text_len = torch::randint(1, T + 1, {B}, torch::kLong);
  b.input.text_len[0] = T;  // the longest prompt sets the width
  // right-pad as EncodeTexts does
  torch::Tensor pos = torch::arange(T).view({1, T});
  b.input.text.masked_fill_(pos >= b.input.text_len.view({B, 1}), muvla::model::Tokenizer::kPad);
  // episode starts: some samples in the first batch, one inside the window
  b.is_first = (torch::rand({B}) < (first_batch ? 0.4 : 0.15)).to(torch::kUInt8);
  b.target = torch::randn({B, c.chunk, c.action_dim}).clamp(-1, 1);
  b.mask = (torch::rand({B, c.chunk}) < 0.8).to(torch::kFloat32);
  b.weight = torch::where(torch::rand({B}) < 0.2, torch::full({B}, 5.0f), torch::ones({B}));
  b.goal = torch::randn({B, 3}) * 0.3;
  b.goal_mask = (torch::rand({B}) < 0.6).to(torch::kFloat32);
  b.end_goal = torch::randn({B, 3}) * 0.3;
  b.end_goal_mask = (torch::rand({B}) < 0.3).to(torch::kFloat32);
  const int64_t K = std::max(c.object_slots, 1);
  b.objects = torch::randn({B, K, 3}) * 0.3;
  b.objects_mask = (torch::rand({B, K}) < 0.7).to(torch::kFloat32);
  b.object_uv = torch::rand({B, K, c.num_cameras, 2}) * 2 - 1;
  b.object_uv_mask = (torch::rand({B, K, c.num_cameras}) < 0.7).to(torch::kFloat32);
  b.cue = torch::randint(0, K, {B}, torch::kLong);
  b.cue_mask = (torch::rand({B}) < 0.8).to(torch::kFloat32);
  b.phases.assign(size_t(B), "act");
  return b;
}

void Put(muvla::core::SafetensorsFile& file, const std::string& name, const torch::Tensor& t) {
  if (t.defined()) file.tensors[name] = muvla::model::ToTensorData(t.detach());
}

double Median(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  return v[v.size() / 2];
}

int Main(int argc, char** argv) {
  CLI::App app{"one TBPTT window of muvla's model, for the PyTorch mirror"};
  std::string out, checkpoint;
  int64_t B = 16, T = 12, seed = 7;
  int window = 2, rounds = 0, threads = 1;
  std::string query_dtype = "float32", compute;
  int64_t query_batch = 1;
  app.add_option("--out", out, "directory to write")->required();
  app.add_option("--checkpoint", checkpoint, "a run or checkpoint dir (default: a fresh model)");
  app.add_option("--batch", B, "batch size")->check(CLI::Range(1, 4096));
  app.add_option("--text", T, "prompt tokens of the longest sample")->check(CLI::Range(1, 48));
  app.add_option("--window", window, "TBPTT K: batches per backward")->check(CLI::Range(1, 64));
  app.add_option("--seed", seed, "seed of the inputs (and of a fresh model)");
  app.add_option("--time", rounds, "time the query and the step, median of this many rounds");
  app.add_option("--threads", threads, "intra-op threads")->check(CLI::Range(1, 256));
  app.add_option("--query-dtype", query_dtype, "the timed query's dtype (the model converted)")
      ->check(CLI::IsMember({"float32", "bfloat16"}));
  app.add_option("--compute", compute, "ModelConfig::compute (default: the model's)")
      ->check(CLI::IsMember({"float32", "bfloat16"}));
  app.add_option("--query-batch", query_batch, "environments per timed query (<= --batch)")
      ->check(CLI::Range(1, 4096));
  CLI11_PARSE(app, argc, argv);
  muvla::core::ConfigureProcess();
  torch::set_num_threads(threads);
  torch::manual_seed(uint64_t(seed));

  ModelConfig config;
  std::map<std::string, float> weights{{"action", 1.0f}};
  float heatmap_sigma = 0.06f;
  bool squared = false;
  muvla::model::Vla model{nullptr};
  if (checkpoint.empty()) {
    model = muvla::model::Vla(config);
  } else {
    muvla::train::LoadedCheckpoint ckpt = muvla::train::LoadCheckpoint(checkpoint);
    config = ckpt.model_config;
    model = ckpt.model;
    weights = muvla::train::LossWeightsOf(ckpt.train_config);
    heatmap_sigma = ckpt.train_config.heatmap_sigma;
    squared = ckpt.train_config.loss == "mse";
  }
  if (!compute.empty()) {
    model->set_compute(compute);
    config.compute = compute;
  }
  model->train();
  model->ConfigureTrainable();
  T = std::min<int64_t>(T, config.max_text_tokens);

  torch::Tensor action_dims = torch::ones({config.action_dim});
  action_dims[config.action_dim - 1] = 0;  // a constant dimension (the loss leaves it out)
  std::vector<TrainBatch> batches;
  for (int k = 0; k < window; ++k) {
    TrainBatch b = RandomBatch(config, B, T, k == 0);
    b.loss_weights = weights;
    b.heatmap_sigma = heatmap_sigma;
    b.squared_loss = squared;
    b.action_dims = action_dims;
    // a term the model has no output for cannot take part (a fresh default model has no heads)
    if (!config.goal_head) b.loss_weights.erase("goal"), b.loss_weights.erase("hindsight");
    if (config.object_slots == 0) b.loss_weights.erase("objects"), b.loss_weights.erase("heatmap");
    if (config.cue_classes == 0 && !config.goal_pointer) b.loss_weights.erase("cue");
    batches.push_back(std::move(b));
  }
  // the carried state: what a previous window left (not M_init)
  const torch::Tensor memory0 = torch::randn({B, config.memory_tokens, config.width}) * 0.5;

  muvla::core::SafetensorsFile file;
  Put(file, "memory", memory0);
  Put(file, "action_dims", action_dims);
  muvla::train::TbpttRule rule(window);
  for (auto& p : model->parameters()) p.mutable_grad() = torch::Tensor();
  torch::Tensor memory = memory0.clone(), acc;
  for (int k = 0; k < window; ++k) {
    const TrainBatch& b = batches[size_t(k)];
    const std::string s = "step" + std::to_string(k) + ".";
    Put(file, s + "images", b.input.images);
    Put(file, s + "proprio", b.input.proprio);
    Put(file, s + "text", b.input.text);
    Put(file, s + "text_len", b.input.text_len);
    Put(file, s + "is_first", b.is_first);
    Put(file, s + "target", b.target);
    Put(file, s + "mask", b.mask);
    Put(file, s + "weight", b.weight);
    Put(file, s + "goal", b.goal);
    Put(file, s + "goal_mask", b.goal_mask);
    Put(file, s + "end_goal", b.end_goal);
    Put(file, s + "end_goal_mask", b.end_goal_mask);
    Put(file, s + "objects", b.objects);
    Put(file, s + "objects_mask", b.objects_mask);
    Put(file, s + "object_uv", b.object_uv);
    Put(file, s + "object_uv_mask", b.object_uv_mask);
    Put(file, s + "cue", b.cue);
    Put(file, s + "cue_mask", b.cue_mask);
    // the forward of ForwardStep, kept whole for the outputs
    muvla::model::VlaInput in = b.input;
    in.memory = muvla::model::ApplyReset(memory, b.is_first, model->InitialMemory(B));
    muvla::model::VlaOutput o = model->forward(in);
    muvla::train::Objective obj = muvla::train::ComputeObjective(o, b);
    Put(file, s + "out.actions", o.actions);
    Put(file, s + "out.memory", o.memory);
    Put(file, s + "out.hidden", o.hidden);
    Put(file, s + "out.goal", o.goal);
    Put(file, s + "out.cue_logits", o.cue_logits);
    Put(file, s + "out.objects", o.objects);
    Put(file, s + "out.keypoints", o.keypoints);
    Put(file, s + "loss", obj.total);
    for (const auto& t : obj.terms) Put(file, s + "term." + t.name, t.value);
    // and ForwardStep itself carries the memory and builds the window's loss, as the trainer does
    torch::Tensor carried = memory;
    muvla::train::RecurrentStep r = muvla::train::ForwardStep(*model, rule, b, carried);
    MUVLA_CHECK(torch::allclose(r.loss, obj.total), "ForwardStep's loss differs from the forward's");
    memory = carried;
    acc = acc.defined() ? acc + r.loss / window : r.loss / window;
  }
  acc.backward();
  Put(file, "window_loss", acc);
  for (const auto& item : model->named_parameters()) {
    if (item.value().grad().defined()) Put(file, "grad." + item.key(), item.value().grad());
  }
  muvla::core::MakeDirs(out);
  muvla::core::WriteSafetensors(out + "/case.safetensors", file);
  muvla::model::SaveModule(*model, out + "/model.safetensors");
  nlohmann::ordered_json meta;
  meta["model"] = nlohmann::json::parse(config.ToJson());
  meta["loss_weights"] = batches[0].loss_weights;
  meta["heatmap_sigma"] = heatmap_sigma;
  meta["squared_loss"] = squared;
  meta["window"] = window;
  meta["batch"] = B;
  meta["checkpoint"] = checkpoint;
  muvla::core::WriteFileAtomic(out + "/config.json", meta.dump(2) + "\n");

  if (rounds > 0) {
    using Clock = std::chrono::steady_clock;
    auto ms = [](Clock::time_point a) {
      return std::chrono::duration<double, std::milli>(Clock::now() - a).count();
    };
    torch::optim::AdamW opt(model->parameters(), torch::optim::AdamWOptions(1e-4));
    std::vector<double> query, step;
    TrainBatch one = batches[0];
    for (auto* t : {&one.input.images, &one.input.proprio, &one.input.text, &one.input.text_len})
      *t = t->slice(0, 0, std::min(query_batch, B));
    // a receding-horizon episode of 20 queries at batch 1 (no grad): the state advances
    auto episode = [&](std::vector<torch::Tensor>* actions) {
      torch::NoGradGuard no_grad;
      torch::Tensor mem = model->InitialMemory(one.input.images.size(0)).clone();
      for (int q = 0; q < 20; ++q) {
        one.input.memory = mem;
        muvla::model::VlaOutput o = model->forward(one.input);
        mem = o.memory;
        if (actions) actions->push_back(o.actions.to(torch::kFloat32));
      }
    };
    for (int r = 0; r < rounds + 1; ++r) {  // the first round warms up
      auto t0 = Clock::now();
      opt.zero_grad();
      torch::Tensor mem = memory0, total;
      for (const TrainBatch& b : batches) {
        muvla::train::RecurrentStep s = muvla::train::ForwardStep(*model, rule, b, mem);
        total = total.defined() ? total + s.loss / window : s.loss / window;
      }
      total.backward();
      opt.step();
      if (r > 0) step.push_back(ms(t0));
    }
    model->eval();
    std::vector<torch::Tensor> reference, converted;
    episode(&reference);
    if (query_dtype == "bfloat16") model->to(torch::kBFloat16);
    episode(&converted);
    double action_error = 0;  // the converted model's largest deviation (normalised actions)
    for (size_t q = 0; q < reference.size(); ++q)
      action_error = std::max(action_error, (converted[q] - reference[q]).abs().max().item<double>());
    for (int r = 0; r < rounds; ++r) {
      auto t0 = Clock::now();
      episode(nullptr);
      query.push_back(ms(t0) / 20);
    }
    // the machine's matmul rate on these threads: torch::mm of 512 × 512 float32
    std::vector<double> mm;
    {
      torch::Tensor a = torch::randn({512, 512}), b = torch::randn({512, 512});
      for (int r = 0; r < rounds + 1; ++r) {
        auto t0 = Clock::now();
        for (int i = 0; i < 10; ++i) torch::mm(a, b);
        if (r > 0) mm.push_back(ms(t0) / 10);
      }
    }
    nlohmann::ordered_json timing;
    timing["threads"] = threads;
    timing["query_dtype"] = query_dtype;
    timing["query_batch"] = one.input.images.size(0);
    timing["query_action_error"] = action_error;
    timing["rounds"] = rounds;
    timing["query_ms"] = Median(query);
    timing["step_ms"] = Median(step);
    timing["forward_flops"] = muvla::model::ForwardFlops(config, T);  // one sample
    timing["step_flops"] = 3.0 * muvla::model::ForwardFlops(config, T) * double(B) * window;
    timing["matmul_gflops"] = 2.0 * 512 * 512 * 512 / (Median(mm) * 1e-3) * 1e-9;
    timing["step_peak_share"] =
        timing["step_flops"].get<double>() / (Median(step) * 1e-3) * 1e-9 /
        timing["matmul_gflops"].get<double>();
    muvla::core::WriteFileAtomic(out + "/timing.json", timing.dump(2) + "\n");
    std::printf("muvla: query %.2f ms, step %.1f ms (%.0f%% of the matmul rate); median of %d, "
                "%d threads\n", timing["query_ms"].get<double>(), timing["step_ms"].get<double>(),
                100 * timing["step_peak_share"].get<double>(), rounds, threads);
  }
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  try {
    return Main(argc, argv);
  } catch (const std::exception& e) {
    std::fprintf(stderr, "model_reference_case: %s\n", e.what());
    return 1;
  }
}
