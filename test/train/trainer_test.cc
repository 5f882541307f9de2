// The training loop end to end on in-memory DelayedCue episodes: exact resume, checkpoint
// refusal with clear messages, the learning-rate schedule.
#include "train/trainer.h"

#include <algorithm>
#include <cmath>
#include <csignal>
#include <filesystem>
#include <fstream>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "core/error.h"
#include "core/files.h"
#include "core/json_file.h"
#include "core/process.h"
#include "core/rng.h"
#include "model/weights.h"
#include "synthetic_episodes.h"
#include "train/checkpoint.h"

namespace muvla::train {
namespace {

namespace fs = std::filesystem;

model::ModelConfig TinyModel() {
  model::ModelConfig c;
  c.image_size = 16;
  c.patch_size = 8;
  c.vit_width = 16;
  c.vit_layers = 1;
  c.vit_heads = 2;
  c.vit_mlp = 32;
  c.width = 32;
  c.layers = 2;
  c.heads = 2;
  c.mlp_hidden = 64;
  c.vocab_size = 64;
  c.memory_tokens = 2;
  return c;
}

TrainConfig TinyTrain(const std::string& out) {
  TrainConfig t;
  t.batch = 4;
  t.tbptt_k = 2;
  t.steps = 6;
  t.warmup_steps = 2;
  t.log_every = 100;
  t.out = out;
  return t;
}

// TinyTrain for an auxiliary head alone: no action loss, TBPTT(1), no augmentation, 8 streams,
// `steps` at `lr` after 10 warm-up steps.
TrainConfig AuxOnlyTrain(const std::string& out, int steps, float lr) {
  TrainConfig t = TinyTrain(out);
  t.steps = steps;
  t.tbptt_k = 1;
  t.lr = lr;
  t.warmup_steps = 10;
  t.augment = false;
  t.batch = 8;
  t.action_loss_weight = 0;
  return t;
}

struct Fixture {
  std::shared_ptr<data::EpisodePool> pool;
  data::NormStats stats;
  model::Tokenizer tokenizer;
};

// The pool of `episodes`, its statistics and a tokenizer of its instructions.
Fixture MakeFixture(std::vector<data::Episode> episodes = DelayedCueEpisodes(12, 100)) {
  Fixture f;
  f.pool = data::EpisodePool::FromEpisodes(std::move(episodes));
  f.stats = f.pool->ComputeStats(false, "test");
  std::vector<std::string> texts;
  for (const auto& e : f.pool->episodes()) texts.push_back(e.instruction);
  f.tokenizer = model::Tokenizer::Build(texts, 64);
  return f;
}

std::string TempDir(const std::string& name) {
  std::string d = (fs::temp_directory_path() / ("muvla_" + name + "_" + std::to_string(getpid()))).string();
  fs::remove_all(d);
  return d;
}

// The loader options of the eval path (no augmentation) for `mc`: `batch` streams, its chunk
// and image size.
data::LoaderOptions EvalLoaderOptions(const model::ModelConfig& mc, int batch) {
  data::LoaderOptions lo;
  lo.batch = batch;
  lo.chunk = mc.chunk;
  lo.image.out_size = mc.image_size;
  lo.augment = false;
  return lo;
}

// MaskedL1 against explicit loops: the mean over unmasked chunk steps and the selected dims.
TEST(MaskedL1, MatchesExplicitLoopsWithStepAndDimMasks) {
  torch::manual_seed(3);
  const int64_t B = 3, H = 4, A = 7;
  torch::Tensor pred = torch::randn({B, H, A}), target = torch::randn({B, H, A});
  torch::Tensor mask = (torch::rand({B, H}) > 0.3).to(torch::kFloat32);
  mask[0][0] = 1.0f;
  torch::Tensor dims = torch::tensor({1.f, 1.f, 0.f, 0.f, 0.f, 0.f, 1.f});
  for (bool with_dims : {false, true}) {
    double sum = 0, count = 0;
    std::vector<double> per(B, 0.0), per_count(B, 0.0);
    for (int64_t b = 0; b < B; ++b)
      for (int64_t h = 0; h < H; ++h) {
        if (mask[b][h].item<float>() == 0.0f) continue;
        for (int64_t a = 0; a < A; ++a) {
          if (with_dims && dims[a].item<float>() == 0.0f) continue;
          const double e = std::fabs(pred[b][h][a].item<double>() - target[b][h][a].item<double>());
          sum += e;
          per[b] += e;
          count += 1;
          per_count[b] += 1;
        }
      }
    torch::Tensor per_sample;
    const double got =
        MaskedL1(pred, target, mask, &per_sample, with_dims ? dims : torch::Tensor()).item<double>();
    EXPECT_NEAR(got, sum / count, 1e-6) << (with_dims ? "with dims" : "all dims");
    for (int64_t b = 0; b < B; ++b) {
      if (per_count[b] > 0) {
        EXPECT_NEAR(per_sample[b].item<double>(), per[b] / per_count[b], 1e-6) << "sample " << b;
      }
    }
  }
  // no gradient reaches a dimension outside the loss
  torch::Tensor p = pred.clone().requires_grad_(true);
  MaskedL1(p, target, mask, nullptr, dims).backward();
  EXPECT_EQ(p.grad().select(2, 3).abs().max().item<float>(), 0.0f);
  EXPECT_GT(p.grad().select(2, 0).abs().max().item<float>(), 0.0f);
}

// Constant action dimensions of the data (DelayedCue: dims 2-5 and the gripper) leave the loss.
TEST(MaskedL1, LossDimsAreTheVaryingOnes) {
  auto pool = data::EpisodePool::FromEpisodes(DelayedCueEpisodes(6, 0, 16, 3, {}));
  const data::NormStats stats = pool->ComputeStats(false, "test");
  torch::Tensor dims = LossActionDims(stats, torch::kCPU);
  ASSERT_EQ(dims.numel(), 7);
  const std::vector<float> want = {1, 1, 0, 0, 0, 0, 0};
  for (int a = 0; a < 7; ++a) EXPECT_EQ(dims[a].item<float>(), want[a]) << "dim " << a;
}

// GoalLoss against an explicit loop (decimetres, masked mean); no visible goal gives 0.
TEST(GoalLoss, MatchesExplicitLoop) {
  torch::manual_seed(4);
  torch::Tensor pred = torch::randn({4, 3}) * 3, goal = torch::randn({4, 3}) * 0.3;
  torch::Tensor mask = torch::tensor({1.f, 0.f, 1.f, 1.f});
  double sum = 0;
  for (int64_t b = 0; b < 4; ++b) {
    if (b == 1) continue;
    for (int64_t d = 0; d < 3; ++d)
      sum += std::fabs(pred[b][d].item<double>() - 10 * goal[b][d].item<double>());
  }
  EXPECT_NEAR(GoalLoss(pred, goal, mask).item<double>(), sum / 9, 1e-5);
  EXPECT_EQ(GoalLoss(pred, goal, torch::zeros({4})).item<double>(), 0.0);
  EXPECT_THROW(GoalLoss(pred, goal.slice(1, 0, 2), mask), core::Error);
}

// ForwardStep: loss = Σ_b w_b·(masked L1 sum of b) / Σ_b w_b·(real steps of b)·A, plus
// goal_loss_weight · GoalLoss; the Trainer refuses a goal loss without a head or without goals.
TEST(Trainer, GoalLossAndOnsetWeightInTheStep) {
  std::vector<data::Episode> eps = DelayedCueEpisodes(6, 100);
  for (size_t i = 0; i < eps.size(); ++i) {
    data::Episode& ep = eps[i];
    ep.info["goal_x"] = 0.1 * double(i);
    ep.info["goal_y"] = -0.2;
    ep.info["goal_z"] = 0.02;
    ep.info["goal_from"] = 1;
  }
  auto [pool, stats, tok] = MakeFixture(std::move(eps));
  model::ModelConfig mc = TinyModel();
  mc.goal_head = true;
  torch::manual_seed(1);
  model::Vla vla(mc);
  data::LoaderOptions lo = EvalLoaderOptions(mc, 4);
  auto loader = data::MakeEpisodicStreams(pool, stats, lo);
  loader->Next();  // step 1 of every stream: the goal is visible
  TrainBatch batch = MakeTrainBatch(loader->Next(), tok, mc, torch::kCPU);
  ASSERT_EQ(batch.goal_mask.sum().item<float>(), 4.0f);
  TbpttRule rule(2);
  auto step = [&](float goal_weight, torch::Tensor weight) {
    TrainBatch b = batch;
    b.loss_weights["goal"] = goal_weight;
    b.weight = weight;
    torch::Tensor memory = vla->InitialMemory(4).detach();
    return ForwardStep(*vla, rule, b, memory);
  };
  RecurrentStep plain = step(0, torch::ones({4}));
  EXPECT_FALSE(plain.Term("goal").defined());
  RecurrentStep with_goal = step(0.7f, torch::ones({4}));
  ASSERT_TRUE(with_goal.Term("goal").defined());
  EXPECT_GT(with_goal.Term("goal").item<double>(), 0.0);
  EXPECT_NEAR(with_goal.loss.item<double>() - plain.loss.item<double>(),
              0.7 * with_goal.Term("goal").item<double>(), 1e-5);
  const torch::Tensor w = torch::tensor({3.f, 1.f, 1.f, 0.5f});
  RecurrentStep weighted = step(0, w);
  const torch::Tensor real = batch.mask.sum(-1);  // real chunk steps per sample
  const double expect = (w * plain.per_sample * real).sum().item<double>() / (w * real).sum().item<double>();
  EXPECT_NEAR(weighted.loss.item<double>(), expect, 1e-5);

  const std::string out = TempDir("goal");
  TrainConfig tc = TinyTrain(out);
  tc.steps = 2;
  tc.goal_loss_weight = 1;
  tc.onset_weight = 4;
  std::vector<double> goal_losses;
  Trainer t(mc, tc, pool, stats, tok);
  t.Run(0, [&](const StepMetrics& m) { goal_losses.push_back(m.terms.at("goal")); });
  ASSERT_EQ(goal_losses.size(), 2u);
  EXPECT_GT(goal_losses[0], 0.0);
  fs::remove_all(out);
  EXPECT_THROW(Trainer(TinyModel(), tc, pool, stats, tok), core::Error);  // no goal head
  auto no_goals = data::EpisodePool::FromEpisodes(DelayedCueEpisodes(2, 100));
  EXPECT_THROW(Trainer(mc, tc, no_goals, stats, tok), core::Error);  // no goal recorded
  tc.goal_loss_weight = -1;
  EXPECT_THROW(tc.Validate(), core::Error);
}

// The hindsight term: the goal head against the demonstration's own last tcp place (no info
// key at all in these episodes), at the steps from the one before the first move; checked
// against an explicit loop over the pool's episodes, logged apart, and not privileged.
TEST(Trainer, HindsightLossIsTheGoalHeadAgainstTheDemonstrationsEnd) {
  auto [pool, stats, tok] = MakeFixture(DelayedCueEpisodes(6, 100));
  model::ModelConfig mc = TinyModel();
  mc.goal_head = true;
  torch::manual_seed(1);
  model::Vla vla(mc);
  data::LoaderOptions lo = EvalLoaderOptions(mc, 4);
  lo.end_goal = true;
  auto loader = data::MakeEpisodicStreams(pool, stats, lo);
  TbpttRule rule(1);
  int checked = 0;
  double worst = 0;
  for (int n = 0; n < 40; ++n) {
    const data::StepBatch sb = loader->Next();
    TrainBatch b = MakeTrainBatch(sb, tok, mc, torch::kCPU);
    b.loss_weights["hindsight"] = 0.6f;
    torch::Tensor memory = vla->InitialMemory(4).detach();
    model::VlaInput in = b.input;
    in.memory = memory;
    torch::Tensor goal;
    {
      torch::NoGradGuard no_grad;
      goal = vla->forward(in).goal;
    }
    RecurrentStep r = ForwardStep(*vla, rule, b, memory);
    ASSERT_TRUE(r.Term("hindsight").defined());
    double sum = 0;
    int count = 0;
    for (int s = 0; s < 4; ++s) {
      const data::Episode& ep = pool->episodes()[size_t(sb.episode[s])];
      int onset = -1;
      for (int t = 0; t < ep.length() && onset < 0; ++t) {
        const core::Action& a = ep.actions[size_t(t)];
        if (std::abs(a[0]) > 1e-6f || std::abs(a[1]) > 1e-6f || std::abs(a[2]) > 1e-6f) onset = t;
      }
      if (onset < 0 || sb.step[s] < onset - 1) continue;
      ++count;
      for (int d = 0; d < 3; ++d)
        sum += std::fabs(goal[s][d].item<double>() - 10.0 * ep.proprio.back()[size_t(d)]);
    }
    const double expect = count > 0 ? sum / (3.0 * count) : 0.0;
    worst = std::max(worst, std::fabs(r.Term("hindsight").item<double>() - expect));
    checked += count;
    RecurrentStep plain = [&] {
      TrainBatch p = b;
      p.loss_weights.erase("hindsight");
      torch::Tensor m0 = vla->InitialMemory(4).detach();
      return ForwardStep(*vla, rule, p, m0);
    }();
    EXPECT_FALSE(plain.Term("hindsight").defined());
    EXPECT_NEAR(r.loss.item<double>() - plain.loss.item<double>(),
                0.6 * r.Term("hindsight").item<double>(), 1e-5);
  }
  EXPECT_GT(checked, 10);
  EXPECT_LT(worst, 1e-5) << "worst |hindsight term - explicit loop| " << worst;

  const std::string out = TempDir("hindsight");
  TrainConfig tc = TinyTrain(out);
  tc.steps = 2;
  tc.hindsight_loss_weight = 1;
  int logged = 0;
  Trainer t(mc, tc, pool, stats, tok);  // no episode records info.goal_*: none needed
  t.Run(0, [&](const StepMetrics& m) { logged += m.terms.count("hindsight"); });
  EXPECT_EQ(logged, 2);
  fs::remove_all(out);
  EXPECT_THROW(Trainer(TinyModel(), tc, pool, stats, tok), core::Error);  // no goal head
  const auto& terms = LossTerms();
  const auto it = std::find_if(terms.begin(), terms.end(), [](const LossTermDef& d) {
    return std::string(d.name) == "hindsight";
  });
  ASSERT_NE(it, terms.end());
  EXPECT_EQ(it->privileged, nullptr) << "the demonstration's end is not simulator state";
  tc.hindsight_loss_weight = -1;
  EXPECT_THROW(tc.Validate(), core::Error);
}

// ObjectLoss against an explicit loop over (sample, object) pairs with mask 1.
TEST(ObjectLoss, MatchesExplicitLoop) {
  torch::manual_seed(5);
  torch::Tensor pred = torch::randn({3, 2, 3}) * 3, objects = torch::randn({3, 2, 3}) * 0.3;
  torch::Tensor mask = torch::tensor({1.f, 0.f, 1.f, 1.f, 0.f, 1.f}).view({3, 2});
  double sum = 0;
  int visible = 0;
  for (int64_t b = 0; b < 3; ++b)
    for (int64_t k = 0; k < 2; ++k) {
      if (mask[b][k].item<float>() == 0) continue;
      ++visible;
      for (int64_t d = 0; d < 3; ++d)
        sum += std::fabs(pred[b][k][d].item<double>() - 10 * objects[b][k][d].item<double>());
    }
  EXPECT_NEAR(ObjectLoss(pred, objects, mask).item<double>(), sum / (3 * visible), 1e-5);
  EXPECT_EQ(ObjectLoss(pred, objects, torch::zeros({3, 2})).item<double>(), 0.0);
  EXPECT_THROW(ObjectLoss(pred, objects.slice(1, 0, 1), mask), core::Error);
}

// The object loss in the step (loss = action loss + λ·ObjectLoss), in the Trainer's metrics, and
// refused without the head or without recorded object places.
TEST(Trainer, ObjectLossInTheStep) {
  std::vector<data::Episode> eps = DelayedCueEpisodes(6, 100);
  for (size_t i = 0; i < eps.size(); ++i) {
    eps[i].info["goal_from"] = 1;
    for (int k = 0; k < 2; ++k) {
      const std::string p = "object" + std::to_string(k) + "_";
      eps[i].info[p + "x"] = 0.1 * double(i) + k;
      eps[i].info[p + "y"] = -0.2;
      eps[i].info[p + "z"] = 0.02;
    }
  }
  auto [pool, stats, tok] = MakeFixture(std::move(eps));
  model::ModelConfig mc = TinyModel();
  mc.object_slots = 2;
  torch::manual_seed(1);
  model::Vla vla(mc);
  data::LoaderOptions lo = EvalLoaderOptions(mc, 4);
  lo.object_slots = 2;
  auto loader = data::MakeEpisodicStreams(pool, stats, lo);
  loader->Next();  // step 1 of every stream: the objects are visible
  TrainBatch batch = MakeTrainBatch(loader->Next(), tok, mc, torch::kCPU);
  ASSERT_EQ(batch.objects_mask.sum().item<float>(), 8.0f);
  TbpttRule rule(2);
  auto step = [&](float weight) {
    TrainBatch b = batch;
    b.loss_weights["objects"] = weight;
    torch::Tensor memory = vla->InitialMemory(4).detach();
    return ForwardStep(*vla, rule, b, memory);
  };
  RecurrentStep plain = step(0), with_obj = step(0.5f);
  EXPECT_FALSE(plain.Term("objects").defined());
  ASSERT_TRUE(with_obj.Term("objects").defined());
  EXPECT_GT(with_obj.Term("objects").item<double>(), 0.0);
  EXPECT_NEAR(with_obj.loss.item<double>() - plain.loss.item<double>(),
              0.5 * with_obj.Term("objects").item<double>(), 1e-5);
  {  // action_loss_weight 0: only the object loss remains
    TrainBatch b = batch;
    b.loss_weights["objects"] = 0.5f;
    b.loss_weights["action"] = 0;
    torch::Tensor memory = vla->InitialMemory(4).detach();
    RecurrentStep only = ForwardStep(*vla, rule, b, memory);
    EXPECT_NEAR(only.loss.item<double>(), 0.5 * only.Term("objects").item<double>(), 1e-6);
  }

  const std::string out = TempDir("objects");
  TrainConfig tc = TinyTrain(out);
  tc.steps = 2;
  tc.object_loss_weight = 1;
  std::vector<double> losses;
  Trainer t(mc, tc, pool, stats, tok);
  t.Run(0, [&](const StepMetrics& m) { losses.push_back(m.terms.at("objects")); });
  ASSERT_EQ(losses.size(), 2u);
  EXPECT_GT(losses[0], 0.0);
  // the terms are logged apart, and the objective is their weighted sum (weights 1 and 0.25)
  {
    tc.action_loss_weight = 0.25f;
    const std::string out2 = TempDir("objects-terms");
    tc.out = out2;
    Trainer t2(mc, tc, pool, stats, tok);
    std::vector<StepMetrics> ms;
    t2.Run(0, [&](const StepMetrics& m) { ms.push_back(m); });
    std::ifstream in(out2 + "/metrics.jsonl");
    std::string line;
    size_t n = 0;
    double worst = 0;
    for (; std::getline(in, line); ++n) {
      ASSERT_LT(n, ms.size());
      const nlohmann::json j = nlohmann::json::parse(line);
      ASSERT_TRUE(j.contains("loss_action") && j.contains("loss_objects")) << line;
      EXPECT_FALSE(j.contains("loss_goal") || j.contains("loss_cue")) << line;  // weight 0
      EXPECT_DOUBLE_EQ(j["loss_action"].get<double>(), ms[n].terms.at("action"));
      EXPECT_DOUBLE_EQ(j["loss_objects"].get<double>(), ms[n].terms.at("objects"));
      worst = std::max(worst, std::abs(j["loss"].get<double>() -
                                       (0.25 * j["loss_action"].get<double>() +
                                        j["loss_objects"].get<double>())));
      EXPECT_GT(std::abs(j["loss"].get<double>() - j["loss_action"].get<double>()), 1e-4) << line;
    }
    EXPECT_EQ(n, ms.size());
    EXPECT_LT(worst, 1e-5) << "worst |loss - Σ weight · term| = " << worst;
    fs::remove_all(out2);
    tc.action_loss_weight = 1;
    tc.out = out;
  }
  fs::remove_all(out);
  EXPECT_THROW(Trainer(TinyModel(), tc, pool, stats, tok), core::Error);  // no object head
  auto none = data::EpisodePool::FromEpisodes(DelayedCueEpisodes(2, 100));
  try {
    Trainer(mc, tc, none, stats, tok);
    ADD_FAILURE() << "episodes without object places were accepted";
  } catch (const core::Error& e) {
    EXPECT_NE(std::string(e.what()).find("records object places"), std::string::npos) << e.what();
  }
  {  // per-step object tracks (the non-cue tasks) are object places too
    std::vector<data::Episode> tracked = DelayedCueEpisodes(2, 100);
    for (data::Episode& ep : tracked) {
      ep.num_objects = 1;
      for (int t = 0; t < ep.length(); ++t) {
        ep.object_places.insert(ep.object_places.end(), {0.1f, 0.2f, 0.02f});
        ep.object_visible.push_back(1);
      }
    }
    tc.steps = 1;
    const std::string out3 = TempDir("objects-tracks");
    tc.out = out3;
    EXPECT_NO_THROW(Trainer(mc, tc, data::EpisodePool::FromEpisodes(std::move(tracked)), stats, tok));
    fs::remove_all(out3);
    tc.out = out;
  }
  tc.object_loss_weight = -1;
  EXPECT_THROW(tc.Validate(), core::Error);
  tc.object_loss_weight = 0;
  tc.action_loss_weight = 0;  // nothing left to train
  EXPECT_THROW(tc.Validate(), core::Error);
}

// HeatmapLoss against explicit loops: per (sample, object, image) with mask 1, the target is a
// Gaussian of std sigma at uv over the cell centres, normalised, and the loss the mean
// KL(target ‖ exp(log_probs)); a map equal to its target gives 0, no masked sample gives 0.
TEST(HeatmapLoss, MatchesExplicitLoops) {
  torch::manual_seed(6);
  const int64_t B = 2, N = 3, C = 4, h = 5, w = 6, K = 2, Nt = 2;
  torch::Tensor lp = torch::log_softmax(torch::randn({B, N, C, h * w}) * 2, 3).view({B, N, C, h, w});
  torch::Tensor uv = torch::rand({B, K, Nt, 2}) * 1.6 - 0.8;
  torch::Tensor mask = torch::tensor({1.f, 0.f, 1.f, 1.f, 0.f, 1.f, 1.f, 1.f}).view({B, K, Nt});
  const double sigma = 0.3;
  auto target = [&](int64_t b, int64_t k, int64_t n) {  // the normalised Gaussian, h·w cells
    std::vector<double> q(h * w);
    double z = 0;
    for (int64_t y = 0; y < h; ++y)
      for (int64_t x = 0; x < w; ++x) {
        const double cx = (x + 0.5) / w * 2 - 1, cy = (y + 0.5) / h * 2 - 1;
        const double dx = cx - uv[b][k][n][0].item<double>(), dy = cy - uv[b][k][n][1].item<double>();
        q[y * w + x] = std::exp(-(dx * dx + dy * dy) / (2 * sigma * sigma));
        z += q[y * w + x];
      }
    for (double& v : q) v /= z;
    return q;
  };
  double sum = 0;
  int count = 0;
  for (int64_t b = 0; b < B; ++b)
    for (int64_t k = 0; k < K; ++k)
      for (int64_t n = 0; n < Nt; ++n) {
        if (mask[b][k][n].item<float>() == 0) continue;
        const std::vector<double> q = target(b, k, n);
        for (int64_t y = 0; y < h; ++y)
          for (int64_t x = 0; x < w; ++x)
            sum += q[y * w + x] * (std::log(q[y * w + x]) - lp[b][n][k][y][x].item<double>());
        ++count;
      }
  const double got = HeatmapLoss(lp, uv, mask, sigma).item<double>();
  EXPECT_NEAR(got, sum / count, 1e-4) << "reference " << sum / count;
  EXPECT_EQ(HeatmapLoss(lp, uv, torch::zeros({B, K, Nt}), sigma).item<double>(), 0.0);
  // log_probs set to the targets of sample 0, object 1, image 0: that one term is 0
  torch::Tensor exact = lp.clone();
  const std::vector<double> q = target(0, 1, 0);
  for (int64_t y = 0; y < h; ++y)
    for (int64_t x = 0; x < w; ++x) exact[0][0][1][y][x] = std::log(q[y * w + x]);
  torch::Tensor only = torch::zeros({B, K, Nt});
  only[0][1][0] = 1;
  EXPECT_NEAR(HeatmapLoss(exact, uv, only, sigma).item<double>(), 0.0, 1e-5);
  EXPECT_THROW(HeatmapLoss(lp, uv, mask.slice(2, 0, 1), sigma), core::Error);
  EXPECT_THROW(HeatmapLoss(lp.slice(2, 0, 1), uv, mask, sigma), core::Error);  // C < K
  EXPECT_THROW(HeatmapLoss(lp, uv, mask, 0.0), core::Error);
}

// Episodes of `size` px frames of a tan table with one `square` px red square at a random place
// per episode (both cameras), its place in info.object0_* (the image spans ±1 dm in x and y),
// visible from step 0, with camera poses under which that place projects onto the square. `baseline` gets the L1 (dm, mean over x, y, z) of predicting the mean place.
std::vector<data::Episode> SquareEpisodes(int size, int square, int count, double* baseline) {
  core::Rng rng(3);
  std::vector<data::Episode> eps;
  for (int i = 0; i < count; ++i) {
    data::Episode ep;
    ep.task = "square";
    ep.seed = uint64_t(i);
    const int row = int(rng.UniformInt(0, size - square)), col = int(rng.UniformInt(0, size - square));
    for (int t = 0; t < 4; ++t) {
      core::Observation obs;
      for (const char* cam : {"base", "wrist"}) {
        core::Image img(size, size, 3);
        for (int y = 0; y < size; ++y)
          for (int x = 0; x < size; ++x) {
            const bool in = y >= row && y < row + square && x >= col && x < col + square;
            img.at(y, x)[0] = in ? 255 : 200;
            img.at(y, x)[1] = in ? 0 : 150;
            img.at(y, x)[2] = in ? 0 : 100;
          }
        obs.cameras.emplace_back(cam, img);
      }
      // 1 dm above the object plane, looking down, image right = +y and down = +x, fovy 90: the
      // square's place projects onto its pixels (LoaderOptions::object_pixels)
      core::CameraPose pose;
      pose.pos = {0, 0, 0.12};
      pose.xmat = {0, -1, 0, 1, 0, 0, 0, 0, 1};
      obs.camera_poses.assign(2, pose);
      obs.instruction = "find the square";
      obs.phase = "act";
      ep.Append(obs, core::Action{}, 0.0f);
    }
    ep.info["goal_from"] = 0;
    ep.info["object0_x"] = 0.1 * ((row + square / 2.0) / size * 2 - 1);
    ep.info["object0_y"] = 0.1 * ((col + square / 2.0) / size * 2 - 1);
    ep.info["object0_z"] = 0.02;
    eps.push_back(std::move(ep));
  }
  double mx = 0, my = 0, b = 0;
  for (const auto& e : eps) mx += e.info.at("object0_x") / count, my += e.info.at("object0_y") / count;
  for (const auto& e : eps)
    b += 10 * (std::fabs(e.info.at("object0_x") - mx) + std::fabs(e.info.at("object0_y") - my)) / (3 * count);
  *baseline = b;
  return eps;
}

// Trains `mc` (object_slots = 1) on the object loss alone for `steps` and expects the mean
// object L1 of the last 30 steps below `ratio` × `baseline` (predicting the mean place).
void TrainObjectHead(model::ModelConfig mc, std::vector<data::Episode> eps, int steps, float lr,
                     const std::string& name, double baseline, double ratio) {
  auto pool = data::EpisodePool::FromEpisodes(std::move(eps));
  const data::NormStats stats = pool->ComputeStats(false, "test");
  const model::Tokenizer tok = model::Tokenizer::Build({"find the square"}, 64);
  mc.object_slots = 1;
  const std::string out = TempDir(name);
  TrainConfig tc = AuxOnlyTrain(out, steps, lr);
  tc.object_loss_weight = 1;
  std::vector<double> losses;
  torch::manual_seed(2);
  Trainer t(mc, tc, pool, stats, tok);
  t.Run(0, [&](const StepMetrics& m) { losses.push_back(m.terms.at("objects")); });
  fs::remove_all(out);
  double last = 0;
  for (size_t i = losses.size() - 30; i < losses.size(); ++i) last += losses[i] / 30;
  std::printf("%s: object loss of the last 30 steps %.3f dm, predicting the mean place %.3f dm\n",
              name.c_str(), last, baseline);
  EXPECT_LT(last, ratio * baseline) << "object loss of the last 30 steps " << last
                                    << " dm against predicting the mean place " << baseline;
}

// The object head learns where a visible object is: 32 px frames, a 4 px square, 32 episodes;
// trained on the object loss alone, the head must fall far below predicting the mean place.
// Needs model.vision_norm: without it the loss stays at 0.48 of the mean's 0.51 (session 7).
TEST(Trainer, ObjectHeadLearnsWhereASquareIs) {
  double baseline = 0;
  std::vector<data::Episode> eps = SquareEpisodes(32, 4, 32, &baseline);
  model::ModelConfig mc = TinyModel();
  mc.image_size = 32;
  mc.vision_norm = true;
  TrainObjectHead(mc, std::move(eps), 300, 1e-3f, "square", baseline, 0.5);
}

// The keypoint tokens learn it where the token head cannot: 64 px frames with the preset's 16 px
// patches and a 4 px square (the token head stays at the mean there: docs/RESULTS.md, session 7
// S3-S6 and session 8's square_toy), 64 episodes.
TEST(Trainer, KeypointsLearnWhereASquareIs) {
  double baseline = 0;
  std::vector<data::Episode> eps = SquareEpisodes(64, 4, 64, &baseline);
  model::ModelConfig mc = TinyModel();
  mc.image_size = 64;
  mc.patch_size = 16;
  mc.keypoints = 4;
  mc.keypoint_channels = 16;
  TrainObjectHead(mc, std::move(eps), 200, 1e-3f, "keypoints", baseline, 0.25);
}

// The heatmap loss through the whole path (recorded camera poses -> loader's object_uv ->
// keypoint map 0's log-softmax) teaches map 0 where the square is: trained on it alone, map 0's
// soft-argmax must come within 0.1 of the square's centre (predicting the centre: ~0.5). Also
// the loss in the step and the refusals.
TEST(Trainer, HeatmapLossTeachesMapZeroTheSquare) {
  double baseline = 0;
  std::vector<data::Episode> eps = SquareEpisodes(32, 4, 32, &baseline);
  auto pool = data::EpisodePool::FromEpisodes(eps);
  const data::NormStats stats = pool->ComputeStats(false, "test");
  const model::Tokenizer tok = model::Tokenizer::Build({"find the square"}, 64);
  model::ModelConfig mc = TinyModel();
  mc.image_size = 32;
  mc.keypoints = 2;
  mc.keypoint_channels = 16;
  mc.object_slots = 1;
  const std::string out = TempDir("heatmap");
  TrainConfig tc = AuxOnlyTrain(out, 150, 1e-3f);
  tc.heatmap_loss_weight = 1;
  tc.heatmap_sigma = 0.1f;
  std::vector<double> losses;
  torch::manual_seed(2);
  Trainer t(mc, tc, pool, stats, tok);
  t.Run(0, [&](const StepMetrics& m) { losses.push_back(m.terms.at("heatmap")); });
  fs::remove_all(out);
  ASSERT_EQ(losses.size(), 150u);
  // map 0's (x, y) on fresh batches of the eval path against the square's projected centre
  data::LoaderOptions lo = EvalLoaderOptions(mc, 8);
  lo.object_slots = 1;
  lo.object_pixels = true;
  auto loader = data::MakeEpisodicStreams(pool, stats, lo);
  torch::NoGradGuard no_grad;
  t.model()->eval();
  double err = 0, centre = 0;
  int n = 0;
  for (int i = 0; i < 8; ++i) {
    data::StepBatch sb = loader->Next();
    TrainBatch b = MakeTrainBatch(sb, tok, mc, torch::kCPU);
    model::VlaInput in = b.input;
    in.memory = t.model()->InitialMemory(8);
    model::VlaOutput o = t.model()->forward(in);
    for (int64_t s = 0; s < 8; ++s)
      for (int64_t c = 0; c < 2; ++c) {
        if (b.object_uv_mask[s][0][c].item<float>() == 0) continue;
        err += (o.keypoints[s][c][0] - b.object_uv[s][0][c]).abs().max().item<double>();
        centre += b.object_uv[s][0][c].abs().max().item<double>();
        ++n;
      }
  }
  ASSERT_GT(n, 64);
  std::printf("heatmap: first loss %.3f, last %.3f nats; map 0 error %.3f (centre %.3f)\n",
              losses.front(), losses.back(), err / n, centre / n);
  EXPECT_LT(losses.back(), 0.5 * losses.front());
  EXPECT_LT(err / n, 0.1) << "map 0 vs the square, predicting the centre " << centre / n;

  mc.keypoints = 0;  // no maps to supervise
  EXPECT_THROW(Trainer(mc, tc, pool, stats, tok), core::Error);
  mc.keypoints = 2;
  std::vector<data::Episode> bare = SquareEpisodes(32, 4, 2, &baseline);
  for (auto& e : bare) e.camera_poses.clear();
  EXPECT_THROW(Trainer(mc, tc, data::EpisodePool::FromEpisodes(std::move(bare)), stats, tok),
               core::Error);  // no camera poses recorded
  tc.heatmap_sigma = 0;
  EXPECT_THROW(tc.Validate(), core::Error);
}

// CueLoss against an explicit loop: the masked mean of −log softmax(logits)[cue] and the count
// of masked samples whose largest logit is the cue; no masked sample gives 0.
TEST(CueLoss, MatchesExplicitLoop) {
  torch::manual_seed(7);
  torch::Tensor logits = torch::randn({5, 4}) * 2;
  torch::Tensor cue = torch::tensor({0, 3, 1, 1, 2}, torch::kLong);
  torch::Tensor mask = torch::tensor({1.f, 1.f, 0.f, 1.f, 1.f});
  double sum = 0, right = 0;
  for (int64_t b = 0; b < 5; ++b) {
    if (b == 2) continue;
    double z = 0, best = -1e30;
    int64_t arg = 0;
    for (int64_t c = 0; c < 4; ++c) {
      const double l = logits[b][c].item<double>();
      z += std::exp(l);
      if (l > best) best = l, arg = c;
    }
    sum += std::log(z) - logits[b][cue[b].item<int64_t>()].item<double>();
    right += arg == cue[b].item<int64_t>();
  }
  torch::Tensor hits;
  EXPECT_NEAR(CueLoss(logits, cue, mask, &hits).item<double>(), sum / 4, 1e-5);
  ASSERT_EQ(hits.sizes(), torch::IntArrayRef({5}));
  EXPECT_EQ(hits.sum().item<double>(), right);
  EXPECT_EQ(hits[2].item<double>(), 0.0) << "a masked-out sample is no hit";
  EXPECT_EQ(CueLoss(logits, cue, torch::zeros({5})).item<double>(), 0.0);
  EXPECT_THROW(CueLoss(logits, cue.to(torch::kInt), mask), core::Error);
  EXPECT_THROW(CueLoss(logits, cue.slice(0, 0, 4), mask), core::Error);
}

// Episodes of `length` steps whose cue (class i mod 3, info.target) is shown once, at t = 0, as
// proprio[c] = 1; every later step is the same blank observation (black images, zero proprio),
// so after t = 0 only a memory can tell the episodes apart. Actions are random (the action
// loss is off where they are used).
std::vector<data::Episode> ProprioCueEpisodes(int count, uint64_t seed, int length) {
  core::Rng rng(seed);
  std::vector<data::Episode> out;
  for (int i = 0; i < count; ++i) {
    data::Episode ep;
    ep.task = "ProprioCue";
    ep.seed = seed + uint64_t(i);
    const int cue = i % 3;  // balanced: a constant guess scores 1/3
    for (int t = 0; t < length; ++t) {
      core::Observation obs;
      obs.cameras.emplace_back("base", core::Image(16, 16, 3));
      obs.cameras.emplace_back("wrist", core::Image(16, 16, 3));
      obs.proprio = {};
      if (t == 0) obs.proprio[size_t(cue)] = 1;
      obs.instruction = "recall the cue";
      obs.phase = t == 0 ? "cue" : "empty";
      core::Action a;
      for (float& v : a) v = float(rng.Uniform(-1, 1));
      ep.Append(obs, a, 0);
    }
    ep.info["target"] = cue;
    out.push_back(std::move(ep));
  }
  return out;
}

// The cue head (action loss off, TBPTT(2), constant lr) trained on ProprioCueEpisodes of 2
// steps; returns its accuracy at the empty steps (t = 1 … 3) of other, 4-step episodes (chance
// 1/3: a memoryless model sees the same input at all of them), so the memory must also hold
// the cue longer than it was trained to. *first_loss and *last_loss get the mean cue loss of
// the first and last 10 training steps, *majority the most frequent cue's share of the scored
// steps (what a constant guess gets). With 5-step training episodes the cue steps are too rare
// and the cue head sat at chance for 300 steps (measured; not explained yet); at 1 cue step in
// 2 it learns in ~150. *pooled and *unseen get the training log's cue accuracy over the last
// 10 steps, at all steps and at the empty steps only (StepMetrics::cue_accuracy_unseen).
double EmptyStepCueAccuracy(int memory_tokens, const std::string& name, double* first_loss,
                            double* last_loss, double* majority, double* pooled, double* unseen) {
  auto pool = data::EpisodePool::FromEpisodes(ProprioCueEpisodes(63, 1, 2));
  auto held_out = data::EpisodePool::FromEpisodes(ProprioCueEpisodes(30, 2, 4));
  const data::NormStats stats = pool->ComputeStats(false, "test");
  const model::Tokenizer tok = model::Tokenizer::Build({"recall the cue"}, 64);
  model::ModelConfig mc = TinyModel();
  mc.memory_tokens = memory_tokens;
  mc.cue_classes = 3;
  const std::string out = TempDir(name);
  TrainConfig tc = AuxOnlyTrain(out, 300, 1e-3f);
  tc.tbptt_k = 2;
  tc.cue_loss_weight = 1;
  tc.schedule = "constant";
  std::vector<double> losses, all, unseen_log;
  torch::manual_seed(3);
  Trainer t(mc, tc, pool, stats, tok);
  t.Run(0, [&](const StepMetrics& m) {
    losses.push_back(m.terms.at("cue"));
    all.push_back(m.cue_accuracy);
    unseen_log.push_back(m.cue_accuracy_unseen);
  });
  fs::remove_all(out);
  auto mean = [](const std::vector<double>& v, size_t from, size_t to) {
    double sum = 0;
    for (size_t i = from; i < to; ++i) sum += v[i];
    return sum / double(to - from);
  };
  const size_t n_log = losses.size();
  *first_loss = mean(losses, 0, 10);
  *last_loss = mean(losses, n_log - 10, n_log);
  *unseen = mean(unseen_log, n_log - 10, n_log);
  *pooled = mean(all, n_log - 10, n_log);
  data::LoaderOptions lo = EvalLoaderOptions(mc, 8);
  lo.cue_classes = 3;
  auto loader = data::MakeEpisodicStreams(held_out, stats, lo);
  torch::NoGradGuard no_grad;
  t.model()->eval();
  torch::Tensor memory = t.model()->InitialMemory(8);
  int right = 0, n = 0, count[3] = {0, 0, 0};
  for (int i = 0; i < 40; ++i) {  // 10 episodes per stream: 30 empty steps
    TrainBatch b = MakeTrainBatch(loader->Next(), tok, mc, torch::kCPU);
    model::VlaInput in = b.input;
    in.memory = model::ApplyReset(memory, b.is_first, t.model()->InitialMemory(8));
    model::VlaOutput o = t.model()->forward(in);
    memory = o.memory;
    torch::Tensor guess = o.cue_logits.argmax(1);
    for (int64_t s = 0; s < 8; ++s) {
      if (b.phases[size_t(s)] != "empty") continue;
      right += guess[s].item<int64_t>() == b.cue[s].item<int64_t>();
      ++count[b.cue[s].item<int64_t>()];
      ++n;
    }
  }
  EXPECT_EQ(n, 8 * 30);
  *majority = double(std::max({count[0], count[1], count[2]})) / std::max(n, 1);
  return double(right) / std::max(n, 1);
}

// The dense cue loss reads the cue out of memory: with m = 2 the cue head names the cue at the
// empty steps; the memoryless model (same data, same budget) stays near chance there. Also the
// loss in the step and the refusals.
TEST(Trainer, CueLossReadsTheCueOutOfMemory) {
  double first = 0, last = 0, first0 = 0, last0 = 0, majority = 0;
  double pooled = 0, unseen = 0, pooled0 = 0, unseen0 = 0;
  const double with_memory =
      EmptyStepCueAccuracy(2, "cue_m2", &first, &last, &majority, &pooled, &unseen);
  const double without =
      EmptyStepCueAccuracy(0, "cue_m0", &first0, &last0, &majority, &pooled0, &unseen0);
  std::printf("cue loss: m = 2 %.3f -> %.3f nats, empty-step accuracy %.3f; m = 0 %.3f -> %.3f, "
              "accuracy %.3f (the most frequent cue's share %.3f); training log, all steps / "
              "cue off screen: m = 2 %.2f / %.2f, m = 0 %.2f / %.2f\n", first, last, with_memory,
              first0, last0, without, majority, pooled, unseen, pooled0, unseen0);
  EXPECT_GT(with_memory, 0.85);
  EXPECT_LT(last, 0.1);
  EXPECT_LT(without, majority + 0.05) << "a memoryless model can only guess a constant";
  // the log's off-screen accuracy tells the two apart; the pooled one does not
  EXPECT_GT(unseen, 0.85);
  EXPECT_LT(unseen0, 0.7);
  EXPECT_GT(pooled0, unseen0 + 0.15) << "the cue steps, where the cue is on screen, need no memory";

  // in the step: loss = action loss + λ·CueLoss
  auto pool = data::EpisodePool::FromEpisodes(DelayedCueEpisodes(4, 100));
  const data::NormStats stats = pool->ComputeStats(false, "test");
  const model::Tokenizer tok = model::Tokenizer::Build({pool->episodes()[0].instruction}, 64);
  model::ModelConfig mc = TinyModel();
  mc.cue_classes = 3;
  torch::manual_seed(1);
  model::Vla vla(mc);
  data::LoaderOptions lo = EvalLoaderOptions(mc, 4);
  lo.cue_classes = 3;
  TrainBatch batch = MakeTrainBatch(data::MakeEpisodicStreams(pool, stats, lo)->Next(), tok, mc,
                                    torch::kCPU);
  ASSERT_EQ(batch.cue_mask.sum().item<float>(), 4.0f);
  TbpttRule rule(2);
  auto step = [&](float weight) {
    TrainBatch b = batch;
    b.loss_weights["cue"] = weight;
    torch::Tensor memory = vla->InitialMemory(4).detach();
    return ForwardStep(*vla, rule, b, memory);
  };
  RecurrentStep plain = step(0), with_cue = step(0.5f);
  EXPECT_FALSE(plain.Term("cue").defined());
  ASSERT_TRUE(with_cue.Term("cue").defined());
  EXPECT_NEAR(with_cue.loss.item<double>() - plain.loss.item<double>(),
              0.5 * with_cue.Term("cue").item<double>(), 1e-5);
  EXPECT_EQ(with_cue.cue_hits.size(0), 4);

  const std::string out = TempDir("cue");
  TrainConfig tc = TinyTrain(out);
  tc.cue_loss_weight = 1;
  EXPECT_THROW(Trainer(TinyModel(), tc, pool, stats, tok), core::Error);  // no cue logits
  std::vector<data::Episode> eps = pool->episodes();
  eps[1].info["target"] = 3;  // not one of the 3 classes
  EXPECT_THROW(Trainer(mc, tc, data::EpisodePool::FromEpisodes(eps), stats, tok), core::Error);
  for (auto& e : eps) e.info.erase("target");
  EXPECT_THROW(Trainer(mc, tc, data::EpisodePool::FromEpisodes(std::move(eps)), stats, tok),
               core::Error);  // no cue recorded
  fs::remove_all(out);
  tc.cue_loss_weight = -1;
  EXPECT_THROW(tc.Validate(), core::Error);
}

TEST(Trainer, ResumeContinuesExactly) {
  Fixture f = MakeFixture();
  const std::string a = TempDir("resume_a"), b = TempDir("resume_b");
  std::vector<double> straight, resumed;
  {
    Trainer t(TinyModel(), TinyTrain(a), f.pool, f.stats, f.tokenizer);
    t.Run(0, [&](const StepMetrics& m) { straight.push_back(m.loss); });
  }
  {
    Trainer t(TinyModel(), TinyTrain(b), f.pool, f.stats, f.tokenizer);
    t.Run(3, [&](const StepMetrics& m) { resumed.push_back(m.loss); });
  }
  {
    Trainer t(TinyModel(), TinyTrain(b), f.pool, f.stats, f.tokenizer);
    t.Resume(b);
    EXPECT_EQ(t.step(), 3);
    t.Run(0, [&](const StepMetrics& m) { resumed.push_back(m.loss); });
  }
  ASSERT_EQ(straight.size(), 6u);
  ASSERT_EQ(resumed.size(), 6u);
  for (size_t i = 0; i < 6; ++i) EXPECT_EQ(straight[i], resumed[i]) << "step " << i + 1;
  // and the final weights agree bit for bit
  auto wa = core::ReadSafetensors(ResolveCheckpoint(a) + "/model.safetensors");
  auto wb = core::ReadSafetensors(ResolveCheckpoint(b) + "/model.safetensors");
  for (const auto& [name, t] : wa.tensors) EXPECT_EQ(t.bytes, wb.at(name).bytes) << name;
  fs::remove_all(a);
  fs::remove_all(b);
}

// SIGTERM / SIGINT during training once lost every step since the last checkpoint: now the step
// in progress finishes, a checkpoint is saved, and Run throws core::Interrupted. Resuming from
// it gives the uninterrupted run's weights bit for bit.
TEST(Trainer, AStopSignalSavesACheckpointAfterTheStepAndResumesExactly) {
  Fixture f = MakeFixture();
  const std::string a = TempDir("stop_a"), b = TempDir("stop_b");
  {
    Trainer t(TinyModel(), TinyTrain(a), f.pool, f.stats, f.tokenizer);
    t.Run();
  }
  {
    const core::StopSignals stop;
    Trainer t(TinyModel(), TinyTrain(b), f.pool, f.stats, f.tokenizer);
    try {
      t.Run(0, [&](const StepMetrics& m) {
        if (m.step == 2) std::raise(SIGTERM);  // arrives during step 2's bookkeeping
      });
      FAIL() << "Run ignored SIGTERM";
    } catch (const core::Interrupted& e) {
      EXPECT_EQ(e.signal(), SIGTERM);
      EXPECT_NE(std::string(e.what()).find("stopped by signal 15 after step 2 of 6"),
                std::string::npos) << e.what();
    }
    EXPECT_EQ(t.step(), 2);
    EXPECT_EQ(ResolveCheckpoint(b), b + "/step-000002");
  }
  {
    Trainer t(TinyModel(), TinyTrain(b), f.pool, f.stats, f.tokenizer);
    t.Resume(b);
    t.Run();  // the StopSignals object is gone: the signal no longer stops anything
  }
  auto wa = core::ReadSafetensors(ResolveCheckpoint(a) + "/model.safetensors");
  auto wb = core::ReadSafetensors(ResolveCheckpoint(b) + "/model.safetensors");
  for (const auto& [name, t] : wa.tensors) EXPECT_EQ(t.bytes, wb.at(name).bytes) << name;
  fs::remove_all(a);
  fs::remove_all(b);
}

TEST(Trainer, LossDecreasesOnTheSyntheticTask) {
  Fixture f = MakeFixture();
  const std::string out = TempDir("decrease");
  TrainConfig tc = TinyTrain(out);
  tc.steps = 60;
  tc.batch = 16;
  tc.lr = 1e-3f;
  std::vector<double> losses;
  Trainer t(TinyModel(), tc, f.pool, f.stats, f.tokenizer);
  t.Run(0, [&](const StepMetrics& m) { losses.push_back(m.loss); });
  // the loss covers only the varying action dims (dx, dy), so it starts near 0.7 and falls
  // slowly under L1 (measured: 0.70 -> 0.60 in 60 steps), not like the all-dims value that the
  // five constant dims pull down within a few steps
  double first = 0, last = 0;
  for (int i = 0; i < 5; ++i) first += losses[size_t(i)] / 5;
  for (int i = 55; i < 60; ++i) last += losses[size_t(i)] / 5;
  EXPECT_LT(last, 0.9 * first) << "first " << first << " last " << last;
  fs::remove_all(out);
}

TEST(Checkpoint, LoadsAndRefusesMismatchesClearly) {
  Fixture f = MakeFixture();
  const std::string out = TempDir("ckpt");
  TrainConfig tc = TinyTrain(out);
  tc.steps = 1;
  Trainer t(TinyModel(), tc, f.pool, f.stats, f.tokenizer);
  t.Run();
  const std::string dir = ResolveCheckpoint(out);
  LoadedCheckpoint ck = LoadCheckpoint(out);
  EXPECT_EQ(ck.step, 1);
  EXPECT_EQ(ck.model_config.ToJson(), TinyModel().ToJson());
  // a model of another width is refused, naming a tensor and both shapes
  model::ModelConfig wide = TinyModel();
  wide.width = 48;
  model::Vla other(wide);
  try {
    model::LoadModule(*other, dir + "/model.safetensors");
    FAIL() << "expected a shape error";
  } catch (const core::Error& e) {
    const std::string msg = e.what();
    EXPECT_NE(msg.find("shape"), std::string::npos) << msg;
    EXPECT_NE(msg.find("in the model"), std::string::npos) << msg;
  }
  // a truncated weights file is refused naming the file
  const std::string bytes = core::ReadFile(dir + "/model.safetensors");
  core::WriteFileAtomic(dir + "/model.safetensors", bytes.substr(0, bytes.size() / 2));
  try {
    LoadCheckpoint(out);
    FAIL() << "expected a truncation error";
  } catch (const core::Error& e) {
    EXPECT_NE(std::string(e.what()).find("model.safetensors"), std::string::npos) << e.what();
  }
  // no temp directory is left behind
  for (const auto& entry : fs::directory_iterator(out))
    EXPECT_EQ(entry.path().string().find(".tmp."), std::string::npos) << entry.path();
  fs::remove_all(out);
}

// --init of every condition from one base: a memoryless base (m = 0) fine-tuned with LoRA into
// a memory model keeps a fresh M_init and copies every base tensor; any other mismatch is
// still refused.
TEST(Checkpoint, InitFromAMemorylessBase) {
  Fixture f = MakeFixture();
  const std::string base_out = TempDir("init_base"), out = TempDir("init_k2");
  model::ModelConfig base = TinyModel();
  base.memory_tokens = 0;
  TrainConfig tc = TinyTrain(base_out);
  tc.steps = 1;
  tc.tbptt_k = 1;
  Trainer(base, tc, f.pool, f.stats, f.tokenizer).Run();
  const std::string base_dir = ResolveCheckpoint(base_out);

  model::ModelConfig k2 = TinyModel();  // m = 2
  k2.lora_rank = 2;
  model::Vla fresh_model(k2);
  const torch::Tensor m_init = model::NamedState(*fresh_model).at("memory_init").clone();
  model::LoadOptions lo;
  lo.allow_missing_lora = true;
  lo.fresh_if_mismatched = {"memory_init"};
  const std::vector<std::string> fresh =
      model::LoadModule(*fresh_model, base_dir + "/model.safetensors", lo);
  ASSERT_EQ(fresh.size(), 1u);
  EXPECT_NE(fresh[0].find("memory_init (file shape (0, 32), model shape (2, 32))"),
            std::string::npos)
      << fresh[0];
  EXPECT_TRUE(torch::equal(model::NamedState(*fresh_model).at("memory_init"), m_init));
  model::Vla base_model(base);
  model::LoadModule(*base_model, base_dir + "/model.safetensors");
  const auto want = model::NamedState(*base_model);
  const auto have = model::NamedState(*fresh_model);
  int copied = 0;
  for (const auto& [name, t] : want) {
    if (name == "memory_init") continue;
    ASSERT_TRUE(have.count(name)) << name;
    EXPECT_TRUE(torch::equal(have.at(name), t)) << name << " not copied from the base";
    ++copied;
  }
  EXPECT_GT(copied, 10);

  // the trainer does the same for --init, and trains; a goal head the base lacks stays fresh
  k2.goal_head = true;
  TrainConfig kc = TinyTrain(out);
  kc.steps = 2;
  kc.init = base_out;
  Trainer t(k2, kc, f.pool, f.stats, f.tokenizer);
  t.Run();
  EXPECT_EQ(t.step(), 2);

  // without the allowance the same file is refused naming the tensor
  k2.goal_head = false;
  model::Vla strict(k2);
  model::LoadOptions strict_lo;
  strict_lo.allow_missing_lora = true;
  try {
    model::LoadModule(*strict, base_dir + "/model.safetensors", strict_lo);
    FAIL() << "expected a memory_init shape error";
  } catch (const core::Error& e) {
    EXPECT_NE(std::string(e.what()).find("'memory_init' has shape"), std::string::npos) << e.what();
  }
  fs::remove_all(base_out);
  fs::remove_all(out);
}

TEST(Schedule, WarmupCosineAndMinimum) {
  TrainConfig c;
  c.lr = 1.0f;
  c.steps = 110;
  c.warmup_steps = 10;
  c.warmup_start = 0.1f;
  c.lr_min_ratio = 0.1f;
  EXPECT_NEAR(LearningRate(c, 0), 0.1, 1e-7);
  EXPECT_NEAR(LearningRate(c, 5), 0.55, 1e-7);
  EXPECT_NEAR(LearningRate(c, 10), 1.0, 1e-7);
  EXPECT_NEAR(LearningRate(c, 60), 0.55, 1e-7);  // half-way down the cosine
  EXPECT_NEAR(LearningRate(c, 110), 0.1, 1e-7);  // lr_min_ratio is a float
  EXPECT_NEAR(LearningRate(c, 500), 0.1, 1e-7);
  c.schedule = "multistep";
  c.decay_step = 50;
  EXPECT_NEAR(LearningRate(c, 49), 1.0, 1e-7);
  EXPECT_NEAR(LearningRate(c, 50), 0.1, 1e-7);
}

TEST(TrainConfig, BadValuesAreRefused) {
  TrainConfig c;
  c.write_rule = "lstm";
  EXPECT_THROW(c.Validate(), core::Error);
  c = TrainConfig();
  c.loader = "shuffled";
  c.tbptt_k = 2;
  EXPECT_THROW(c.Validate(), core::Error);
  c = TrainConfig();
  c.goal_steps = "always";
  EXPECT_THROW(c.Validate(), core::Error);
  c = TrainConfig();
  c.onset_weight = -2;
  EXPECT_THROW(c.Validate(), core::Error);
}

// A step reads K batches under TBPTT (times grad_accum); the EMA write reads one.
TEST(TrainConfig, BatchesOfCountsTheWindowAndAccumulation) {
  TrainConfig c;
  c.tbptt_k = 8;
  c.grad_accum = 3;
  EXPECT_EQ(c.BatchesOf(1500), 1500 * 8 * 3);
  c.write_rule = "ema";
  EXPECT_EQ(c.BatchesOf(1500), 1500 * 3);
  EXPECT_EQ(c.BatchesOf(0), 0);
}


// --init under the strict rule (InitFrom): a tensor whose shape differs is an error naming it
// unless train.init_fresh covers it (or it is memory_init); a module the condition adds starts
// fresh; the fresh ones are returned and land in trainer.json. R3 (first_frame) loads a
// perception model trained without the first frame whole: its keypoint ids and object head
// keep their shapes, only the first frame's id offset (kp_first_id, zero) is new.
TEST(Trainer, InitRefusesShapeMismatchesUnlessAllowed) {
  model::ModelConfig base = TinyModel();
  base.keypoints = 3;
  base.keypoint_channels = 4;
  base.object_slots = 3;
  base.object_tied_keypoints = true;
  base.goal_head = true;
  torch::manual_seed(3);
  model::Vla perception(base);
  const std::string dir = TempDir("init_strict");
  fs::create_directories(dir);
  model::SaveModule(*perception, dir + "/model.safetensors");

  model::ModelConfig more_maps = base;
  more_maps.keypoints = 4;  // kp_conv3 (maps), kp_id, kp_log_temp change shape
  {
    model::Vla m(more_maps);
    try {
      InitFrom(*m, dir, {}, false);
      ADD_FAILURE() << "a shape mismatch loaded without train.init_fresh";
    } catch (const core::Error& e) {
      const std::string msg = e.what();
      for (const char* name : {"kp_conv3.weight", "kp_id", "kp_log_temp"})
        EXPECT_NE(msg.find(name), std::string::npos) << "the error does not name " << name << ": " << msg;
      EXPECT_NE(msg.find("train.init_fresh"), std::string::npos) << msg;
      EXPECT_EQ(msg.find("vit_pos"), std::string::npos) << "names a tensor that matches: " << msg;
    }
    EXPECT_THROW(InitFrom(*m, dir, {"kp_conv3", "kp_id", "kp_log_temp", "no_such"}, false),
                 core::Error);  // an entry that names nothing
    const std::vector<std::string> fresh =
        InitFrom(*m, dir, {"kp_conv3", "kp_id", "kp_log_temp"}, false);
    EXPECT_EQ(fresh.size(), 4u);  // kp_conv3.weight, kp_conv3.bias, kp_id, kp_log_temp
    for (const std::string& f : fresh) EXPECT_EQ(f.rfind("kp_", 0), 0u) << f;
  }
  {  // m = 0 from an m = 2 base: memory_init needs no listing
    model::ModelConfig m0 = base;
    m0.memory_tokens = 0;
    model::Vla m(m0);
    const std::vector<std::string> fresh = InitFrom(*m, dir, {}, false);
    ASSERT_EQ(fresh.size(), 1u);
    EXPECT_EQ(fresh[0].rfind("memory_init", 0), 0u) << fresh[0];
  }
  {  // R3 from the perception model: everything loads but the new first-frame id offset
    model::ModelConfig r3 = base;
    r3.first_frame = true;
    model::Vla m(r3);
    const std::vector<std::string> fresh = InitFrom(*m, dir, {}, false);
    ASSERT_EQ(fresh.size(), 1u) << fresh[0];
    EXPECT_EQ(fresh[0].rfind("kp_first_id", 0), 0u) << fresh[0];
    auto loaded = model::NamedState(*m), source = model::NamedState(*perception);
    for (const char* name : {"kp_id", "kp_conv1.weight", "head_obj1.weight", "head_goal2.weight"})
      EXPECT_TRUE(torch::equal(loaded.at(name), source.at(name))) << name << " was not loaded";
  }
  {  // through the Trainer: the fresh list in the log's place, trainer.json
    std::vector<data::Episode> eps = DelayedCueEpisodes(4, 100);
    auto [pool, stats, tok] = MakeFixture(std::move(eps));
    model::ModelConfig m0 = base;
    m0.memory_tokens = 0;
    const std::string out = TempDir("init_strict_run");
    TrainConfig tc = TinyTrain(out);
    tc.steps = 1;
    tc.init = dir;
    Trainer t(m0, tc, pool, stats, tok);
    ASSERT_EQ(t.init_fresh().size(), 1u);
    t.Run();
    const nlohmann::json tj = core::ReadJsonFile(out + "/step-000001/trainer.json");
    ASSERT_TRUE(tj.contains("init")) << tj.dump();
    EXPECT_EQ(tj["init"]["from"].get<std::string>(), dir);
    EXPECT_EQ(tj["init"]["fresh"].size(), 1u);
    tc.init_fresh = {"vit_pos"};  // allowed but unneeded: fine
    EXPECT_NO_THROW(Trainer(m0, tc, pool, stats, tok));
    model::ModelConfig wide = m0;
    wide.keypoints = 4;
    tc.init_fresh = {};
    EXPECT_THROW(Trainer(wide, tc, pool, stats, tok), core::Error);
    fs::remove_all(out);
  }
  fs::remove_all(dir);
}

// The window of Trainer::TrainStep, through TrainStep itself. Over three optimizer steps its
// gradients must equal a reference that runs the same batches (a second loader, same options)
// through ForwardStep with the graph carried inside each window of K batches and cut between
// windows (weights copied from the trainer before each step). A trainer that never detaches
// fails at step 2 (backward through step 1's freed graph); one that detaches after every batch,
// or counts K ± 1 batches per window, gives other gradients: the test computes those three
// wrong references too and checks that each is farther from the right one than the tolerance.
namespace {

using Grads = std::map<std::string, torch::Tensor>;

data::LoaderOptions TrainerLoaderOptions(const model::ModelConfig& mc, const TrainConfig& tc) {
  data::LoaderOptions lo;  // as the Trainer builds it for an action-loss-only config
  lo.batch = tc.batch;
  lo.chunk = mc.chunk;
  lo.seed = tc.seed;
  lo.image.out_size = mc.image_size;
  lo.augment = tc.augment;
  lo.onset_weight = tc.onset_weight;
  lo.goal_until_onset = tc.goal_steps == "until_onset";
  return lo;
}

void CopyWeights(model::Vla& from, model::Vla& to) {
  torch::NoGradGuard g;
  auto src = model::NamedState(*from);
  for (auto& [name, t] : model::NamedState(*to)) t.copy_(src.at(name));
}

Grads GradsOf(model::Vla& m) {
  Grads g;
  for (const auto& p : m->named_parameters())
    if (p.value().grad().defined()) g[p.key()] = p.value().grad().clone();
  return g;
}

// max |a − b| over every tensor, relative to max |b|
double RelDiff(const Grads& a, const Grads& b) {
  double worst = 0, scale = 0;
  for (const auto& [name, t] : b) {
    scale = std::max(scale, t.abs().max().item<double>());
    auto it = a.find(name);
    worst = std::max(worst, it == a.end() ? t.abs().max().item<double>()
                                          : (it->second - t).abs().max().item<double>());
  }
  return worst / std::max(scale, 1e-30);
}

// One reference optimizer step's gradients: `batches` loader batches through ForwardStep, the
// memory detached after every `window` of them, the loss of each batch divided by `denom`.
Grads ReferenceStep(model::Vla& m, data::Loader& loader, const model::Tokenizer& tok,
                    const model::ModelConfig& mc, const TrainConfig& tc,
                    const torch::Tensor& dims, int batches, int window, double denom,
                    torch::Tensor& memory) {
  m->zero_grad();
  TbpttRule rule(window);
  torch::Tensor acc;
  for (int k = 0; k < batches; ++k) {
    TrainBatch b = MakeTrainBatch(loader.Next(), tok, mc, torch::kCPU);
    b.action_dims = dims;
    b.loss_weights = LossWeightsOf(tc);
    RecurrentStep r = ForwardStep(*m, rule, b, memory);
    acc = acc.defined() ? acc + r.loss / denom : r.loss / denom;
    if ((k + 1) % window == 0 || k + 1 == batches) {
      acc.backward();
      acc = torch::Tensor();
      memory = memory.detach();
    }
  }
  return GradsOf(m);
}

}  // namespace

TEST(Trainer, TbpttWindowOfTrainStepMatchesAnExplicitWindowedReference) {
  Fixture f = MakeFixture();
  const model::ModelConfig mc = TinyModel();
  const int K = 3;
  const std::string out = TempDir("window");
  TrainConfig tc = TinyTrain(out);
  tc.tbptt_k = K;
  tc.augment = false;
  tc.lr = 3e-3;
  Trainer t(mc, tc, f.pool, f.stats, f.tokenizer);
  const torch::Tensor dims = LossActionDims(f.stats, torch::kCPU);
  struct Variant {
    const char* what;
    int batches, window;
    std::unique_ptr<data::Loader> loader;
    torch::Tensor memory;
    double worst = 0;  // max over steps of RelDiff against the right reference
  };
  std::vector<Variant> variants;
  variants.push_back({"right: K batches, one window", K, K, nullptr, {}});
  variants.push_back({"detach after every batch", K, 1, nullptr, {}});
  variants.push_back({"K - 1 batches per window", K - 1, K - 1, nullptr, {}});
  variants.push_back({"K + 1 batches per window", K + 1, K + 1, nullptr, {}});
  model::Vla ref(mc);
  for (Variant& v : variants) {
    v.loader = data::MakeEpisodicStreams(f.pool, f.stats, TrainerLoaderOptions(mc, tc));
    v.memory = ref->InitialMemory(tc.batch).detach().clone();
  }
  double worst_right = 0;
  for (int step = 0; step < 3; ++step) {
    Grads right;
    for (Variant& v : variants) {
      CopyWeights(t.model(), ref);
      Grads g = ReferenceStep(ref, *v.loader, f.tokenizer, mc, tc, dims, v.batches, v.window,
                              double(v.batches), v.memory);
      if (right.empty()) right = g;
      else v.worst = std::max(v.worst, RelDiff(g, right));
    }
    t.TrainStep();
    const double d = RelDiff(GradsOf(t.model()), right);
    worst_right = std::max(worst_right, d);
    EXPECT_LT(d, 1e-5) << "step " << step + 1 << ": TrainStep's gradients differ from the "
                       << "reference with windows of K = " << K << " by " << d << " (relative)";
  }
  for (size_t i = 1; i < variants.size(); ++i)
    EXPECT_GT(variants[i].worst, 1e-3)
        << "the reference '" << variants[i].what << "' is only " << variants[i].worst
        << " from the right one: this test could not tell that bug apart";
  std::printf("worst relative gradient error of TrainStep: %.2e; wrong windows differ by %.2e, "
              "%.2e, %.2e\n", worst_right, variants[1].worst, variants[2].worst, variants[3].worst);
  fs::remove_all(out);
}

// A window as long as the episode is full BPTT: with every episode T steps long and K = T, each
// window of every stream is one whole episode, and TrainStep's gradients equal those of an
// explicit unroll from M_init (no ApplyReset, no write rule): M ← M_init; for t < T:
// â_t, M ← Vla(o_t, M); loss = Σ_t L1(â_t, a_t) / T.
TEST(Trainer, WindowAsLongAsTheEpisodeIsFullBptt) {
  const int T = 4;
  std::vector<data::Episode> eps = DelayedCueEpisodes(6, 300);
  for (data::Episode& ep : eps) {
    ASSERT_GE(ep.length(), T);
    ep.Truncate(T);
  }
  auto [pool, stats, tok] = MakeFixture(std::move(eps));
  const model::ModelConfig mc = TinyModel();
  const std::string out = TempDir("full_bptt");
  TrainConfig tc = TinyTrain(out);
  tc.tbptt_k = T;
  tc.augment = false;
  tc.lr = 3e-3;
  Trainer t(mc, tc, pool, stats, tok);
  const torch::Tensor dims = LossActionDims(stats, torch::kCPU);
  auto loader = data::MakeEpisodicStreams(pool, stats, TrainerLoaderOptions(mc, tc));
  model::Vla ref(mc);
  double worst = 0;
  for (int step = 0; step < 3; ++step) {
    CopyWeights(t.model(), ref);
    ref->zero_grad();
    torch::Tensor memory = ref->InitialMemory(tc.batch);
    torch::Tensor loss = torch::zeros({});
    for (int s = 0; s < T; ++s) {
      TrainBatch b = MakeTrainBatch(loader->Next(), tok, mc, torch::kCPU);
      const int64_t firsts = b.is_first.sum().item<int64_t>();
      ASSERT_EQ(firsts, s == 0 ? tc.batch : 0) << "window " << step << " step " << s
                                               << ": the episodes are not aligned with it";
      model::VlaInput in = b.input;
      in.memory = memory;
      model::VlaOutput o = ref->forward(in);
      loss = loss + MaskedL1(o.actions, b.target, b.mask, nullptr, dims) / double(T);
      memory = o.memory;
    }
    loss.backward();
    const Grads want = GradsOf(ref);
    t.TrainStep();
    const double d = RelDiff(GradsOf(t.model()), want);
    worst = std::max(worst, d);
    EXPECT_LT(d, 1e-5) << "step " << step + 1 << ": K = T differs from full BPTT by " << d;
  }
  std::printf("K = T against full BPTT: worst relative gradient error %.2e\n", worst);
  fs::remove_all(out);
}

}  // namespace
}  // namespace muvla::train
