// The small VLA that tests train until it learns something (memory_learns_test,
// instruction_test): one 16 px patch per camera, D = 64, two blocks, a chunk of H = 4. About
// 40 optimizer steps per second on one core at B = 16; its action read-out needs ~1500-3000
// steps to leave the mean action (docs/RESULTS.md, issue 2; test/eval/instruction_test.cc).
#pragma once

#include "model/config.h"

namespace muvla {

inline model::ModelConfig SmallLearningModel(int memory_tokens) {
  model::ModelConfig mc;
  mc.image_size = 16;
  mc.patch_size = 16;
  mc.vit_width = 32;
  mc.vit_layers = 1;
  mc.vit_heads = 2;
  mc.vit_mlp = 64;
  mc.width = 64;
  mc.layers = 2;
  mc.heads = 4;
  mc.mlp_hidden = 128;
  mc.vocab_size = 64;
  mc.chunk = 4;
  mc.memory_tokens = memory_tokens;
  return mc;
}

}  // namespace muvla
