// Gradient reach of the write rules through the real loop step (ForwardStep):
// TBPTT: inside a K-step window the loss at step k reaches the memory read k' <= k steps into
// the window and nothing before the window boundary; EMA: no cross-step gradient at all.
#include "train/write_rule.h"

#include <gtest/gtest.h>

#include "train/trainer.h"

namespace muvla::train {
namespace {

model::ModelConfig Tiny() {
  model::ModelConfig c;
  c.image_size = 8;
  c.patch_size = 4;
  c.vit_width = 16;
  c.vit_layers = 1;
  c.vit_heads = 2;
  c.vit_mlp = 16;
  c.width = 16;
  c.layers = 2;
  c.heads = 2;
  c.mlp_hidden = 24;
  c.vocab_size = 16;
  c.chunk = 2;
  c.action_dim = 7;
  c.memory_tokens = 2;
  return c;
}

TrainBatch RandomBatch(const model::ModelConfig& c, int64_t B, bool first) {
  TrainBatch b;
  b.input.images = torch::rand({B, c.num_images(), 3, c.image_size, c.image_size});
  b.input.proprio = torch::randn({B, c.proprio_dim});
  b.input.text = torch::randint(4, c.vocab_size, {B, 3}, torch::kLong);
  b.input.text_len = torch::full({B}, 3, torch::kLong);
  b.is_first = torch::full({B}, first ? 1 : 0, torch::kUInt8);
  b.target = torch::randn({B, c.chunk, c.action_dim});
  b.mask = torch::ones({B, c.chunk});
  b.phases.assign(size_t(B), "act");
  return b;
}

// does `loss` depend on `x`? (gradient defined and non-zero)
bool Reaches(const torch::Tensor& loss, const torch::Tensor& x) {
  auto g = torch::autograd::grad({loss}, {x}, {}, /*retain_graph=*/true, /*create_graph=*/false,
                                 /*allow_unused=*/true);
  return g[0].defined() && g[0].abs().sum().item<double>() > 0;
}

TEST(WriteRule, TbpttReachesBackInsideTheWindowOnly) {
  torch::manual_seed(0);
  model::ModelConfig c = Tiny();
  model::Vla vla(c);
  TbpttRule rule(3);
  torch::Tensor memory = vla->InitialMemory(2).detach().clone();
  // window 1 (3 steps), then the boundary detach, then window 2
  std::vector<RecurrentStep> w1, w2;
  for (int k = 0; k < 3; ++k) {
    w1.push_back(ForwardStep(*vla, rule, RandomBatch(c, 2, k == 0), memory));
    w1.back().memory_in.retain_grad();
  }
  memory = memory.detach();
  for (int k = 0; k < 3; ++k) w2.push_back(ForwardStep(*vla, rule, RandomBatch(c, 2, false), memory));
  // inside window 1: loss k reaches memory_in j for j <= k (j >= 1: M_0 = M_init is a
  // non-leaf expand, tested through memory_init below), not j > k
  EXPECT_TRUE(Reaches(w1[2].loss, w1[1].memory_in));
  EXPECT_TRUE(Reaches(w1[2].loss, w1[2].memory_in));
  EXPECT_TRUE(Reaches(w1[1].loss, w1[1].memory_in));
  EXPECT_FALSE(Reaches(w1[1].loss, w1[2].memory_in));
  // loss at step 2 reaches M_init through the reset at step 0 (two memory updates back)
  torch::Tensor init;
  for (auto& p : vla->named_parameters())
    if (p.key() == "memory_init") init = p.value();
  EXPECT_TRUE(Reaches(w1[2].loss, init));
  // nothing crosses the window boundary
  EXPECT_FALSE(Reaches(w2[0].loss, w1[2].memory_in));
  EXPECT_FALSE(Reaches(w2[2].loss, w1[1].memory_in));
  EXPECT_TRUE(Reaches(w2[2].loss, w2[1].memory_in));
  // and no window-2 loss reaches M_init (no reset in window 2)
  EXPECT_FALSE(Reaches(w2[2].loss, init));
}

TEST(WriteRule, EmaHasNoCrossStepGradient) {
  torch::manual_seed(1);
  model::ModelConfig c = Tiny();
  model::Vla vla(c);
  EmaRule rule(0.1);
  torch::Tensor memory = vla->InitialMemory(2).detach().clone();
  std::vector<RecurrentStep> steps;
  for (int k = 0; k < 3; ++k) steps.push_back(ForwardStep(*vla, rule, RandomBatch(c, 2, k == 0), memory));
  // the loss of a step reaches its own memory input but never an earlier step's
  EXPECT_TRUE(Reaches(steps[2].loss, steps[2].memory_in));
  EXPECT_FALSE(Reaches(steps[2].loss, steps[1].memory_in));
  EXPECT_FALSE(Reaches(steps[2].loss, steps[0].memory_in));
  EXPECT_FALSE(Reaches(steps[1].loss, steps[0].memory_in));
  EXPECT_FALSE(memory.requires_grad());
  // EMA arithmetic: M_{t+1} = α M' + (1 − α) M_t
  torch::Tensor m0 = torch::randn({1, 2, 16}), r = torch::randn({1, 2, 16});
  EXPECT_TRUE(torch::allclose(rule.Next(r, m0), 0.1 * r + 0.9 * m0));
}

TEST(WriteRule, ResetSlotsOnlyFeedMemoryInit) {
  // slot 0 starts an episode inside the window, slot 1 does not: M_init's gradient equals the
  // gradient from slot 0's loss only
  torch::manual_seed(2);
  model::ModelConfig c = Tiny();
  model::Vla vla(c);
  TbpttRule rule(1);
  torch::Tensor memory = torch::randn({2, c.memory_tokens, c.width});
  TrainBatch b = RandomBatch(c, 2, false);
  b.is_first = torch::tensor({1, 0}, torch::kUInt8);
  RecurrentStep s = ForwardStep(*vla, rule, b, memory);
  torch::Tensor init;
  for (auto& p : vla->named_parameters())
    if (p.key() == "memory_init") init = p.value();
  model::VlaOutput out1;
  {
    model::VlaInput in = b.input;
    in.memory = s.memory_in;
    out1 = vla->forward(in);
  }
  torch::Tensor loss_slot1 = (out1.actions[1] - b.target[1]).abs().sum();
  torch::Tensor loss_slot0 = (out1.actions[0] - b.target[0]).abs().sum();
  EXPECT_FALSE(Reaches(loss_slot1, init));
  EXPECT_TRUE(Reaches(loss_slot0, init));
}

}  // namespace
}  // namespace muvla::train
