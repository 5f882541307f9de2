// The training loop end to end on in-memory DelayedCue episodes: exact resume, checkpoint
// refusal with clear messages, the learning-rate schedule.
#include "train/trainer.h"

#include <filesystem>
#include <fstream>

#include <gtest/gtest.h>

#include "core/error.h"
#include "core/files.h"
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

struct Fixture {
  std::shared_ptr<data::EpisodePool> pool;
  data::NormStats stats;
  model::Tokenizer tokenizer;
};

Fixture MakeFixture() {
  Fixture f;
  f.pool = data::EpisodePool::FromEpisodes(DelayedCueEpisodes(12, 100));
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

TEST(Trainer, LossDecreasesOnTheSyntheticTask) {
  Fixture f = MakeFixture();
  const std::string out = TempDir("decrease");
  TrainConfig tc = TinyTrain(out);
  tc.steps = 40;
  tc.lr = 1e-3f;
  std::vector<double> losses;
  Trainer t(TinyModel(), tc, f.pool, f.stats, f.tokenizer);
  t.Run(0, [&](const StepMetrics& m) { losses.push_back(m.loss); });
  double first = 0, last = 0;
  for (int i = 0; i < 5; ++i) first += losses[size_t(i)] / 5;
  for (int i = 35; i < 40; ++i) last += losses[size_t(i)] / 5;
  EXPECT_LT(last, 0.7 * first) << "first " << first << " last " << last;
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
}

}  // namespace
}  // namespace muvla::train
