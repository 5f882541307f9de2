// A tiny VLA checkpoint for tests that need a trained policy (eval, diag): trained for two steps
// on in-memory DelayedCue episodes, saved under `out` and loaded as `muvla eval` loads it.
// Needs test/train on the include path (synthetic_episodes.h) and links muvla::train.
#pragma once

#include <memory>
#include <string>
#include <vector>

#include "data/dataset.h"
#include "synthetic_episodes.h"
#include "train/checkpoint.h"
#include "train/trainer.h"

namespace muvla {

// A VLA trained for two steps on in-memory DelayedCue episodes, saved and loaded as eval uses it.
inline std::shared_ptr<train::LoadedCheckpoint> TinyCheckpoint(const std::string& out,
                                                             int memory_tokens = 2) {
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
  c.memory_tokens = memory_tokens;
  train::TrainConfig t;
  t.batch = 4;
  t.tbptt_k = 2;
  t.steps = 2;
  t.warmup_steps = 1;
  t.log_every = 100;
  t.out = out;
  auto pool = data::EpisodePool::FromEpisodes(train::DelayedCueEpisodes(8, 100));
  const data::NormStats stats = pool->ComputeStats(false, "test");
  std::vector<std::string> texts;
  for (const auto& e : pool->episodes()) texts.push_back(e.instruction);
  const model::Tokenizer tokenizer = model::Tokenizer::Build(texts, 64);
  {
    train::Trainer trainer(c, t, pool, stats, tokenizer);
    trainer.Run();
  }
  return std::make_shared<train::LoadedCheckpoint>(train::LoadCheckpoint(out));
}

}  // namespace muvla
