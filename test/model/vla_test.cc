// The Vla: the memory-action guard (bit-identical context under perturbed action inputs, zero
// gradient), the per-sample mask against a naive construction, m = 0, LoRA merge, conv stem.
#include "model/vla.h"

#include "core/error.h"
#include "model/weights.h"

#include <cstdio>
#include <limits>

#include <tuple>

#include <gtest/gtest.h>

namespace muvla::model {
namespace {

ModelConfig Tiny(MaskMode mode, int m = 3) {
  ModelConfig c;
  c.image_size = 8;
  c.patch_size = 4;
  c.num_cameras = 2;
  c.vit_width = 16;
  c.vit_layers = 1;
  c.vit_heads = 2;
  c.vit_mlp = 32;
  c.width = 16;
  c.layers = 2;
  c.heads = 2;
  c.mlp_hidden = 24;
  c.vocab_size = 32;
  c.chunk = 2;
  c.action_dim = 3;
  c.memory_tokens = m;
  c.mask_mode = mode;
  return c;
}

// Tiny with 4 keypoint maps of 4 channels and a tied object head of 3 slots.
ModelConfig TiedTiny() {
  ModelConfig c = Tiny(MaskMode::kCustom);
  c.keypoints = 4;
  c.keypoint_channels = 4;
  c.object_slots = 3;
  c.object_tied_keypoints = true;
  return c;
}

VlaInput RandomInput(Vla& vla, int64_t B, std::vector<int64_t> lens) {
  const ModelConfig& c = vla->config();
  VlaInput in;
  in.images = torch::rand({B, c.num_images(), 3, c.image_size, c.image_size});
  in.proprio = torch::randn({B, c.proprio_dim});
  const int64_t T = *std::max_element(lens.begin(), lens.end());
  in.text = torch::randint(4, c.vocab_size, {B, T}, torch::kLong);
  in.text_len = torch::tensor(lens, torch::kLong);
  for (int64_t b = 0; b < B; ++b) in.text.index_put_({b, torch::indexing::Slice(lens[b])}, 0);
  in.memory = torch::randn({B, c.memory_tokens, c.width}) * 0.5;
  return in;
}

// Sample s of `in` as a batch of one; text_tokens > 0 cuts the prompt's padding to that length.
VlaInput Sample(const VlaInput& in, int64_t s, int64_t text_tokens = 0) {
  VlaInput one;
  one.images = in.images.slice(0, s, s + 1);
  one.proprio = in.proprio.slice(0, s, s + 1);
  one.text = in.text.slice(0, s, s + 1);
  if (text_tokens > 0) one.text = one.text.slice(1, 0, text_tokens);
  one.text_len = in.text_len.slice(0, s, s + 1);
  one.memory = in.memory.slice(0, s, s + 1);
  return one;
}

// After a backward: parameter `name` of `vla` received a non-zero gradient (`reached`), or none.
void ExpectGradient(Vla& vla, const std::string& name, bool reached) {
  const auto params = vla->named_parameters();  // find() points into it (ASan: a temporary once)
  const torch::Tensor* p = params.find(name);
  ASSERT_NE(p, nullptr) << name;
  if (reached) {
    ASSERT_TRUE(p->grad().defined()) << name;
    EXPECT_GT(p->grad().abs().max().item<float>(), 0.0f) << name;
  } else {
    EXPECT_TRUE(!p->grad().defined() || p->grad().abs().max().item<float>() == 0.0f) << name;
  }
}

TEST(Vla, OutputShapes) {
  torch::manual_seed(0);
  Vla vla(Tiny(MaskMode::kCustom));
  VlaInput in = RandomInput(vla, 2, {4, 6});
  VlaOutput out = vla->forward(in);
  EXPECT_EQ(out.actions.sizes(), (std::vector<int64_t>{2, 2, 3}));
  EXPECT_EQ(out.memory.sizes(), (std::vector<int64_t>{2, 3, 16}));
  EXPECT_EQ(out.hidden.size(1), vla->sequence_length(6));
}

TEST(Vla, ConvStemTokensAndGradient) {
  torch::manual_seed(0);
  ModelConfig c = Tiny(MaskMode::kCustom);
  c.image_size = 16;
  c.patch_size = 8;
  c.vit_stem = "conv";
  EXPECT_EQ(c.conv_stem_channels(), (std::vector<int>{16, 16, 16}));
  Vla vla(c);
  EXPECT_EQ(vla->named_parameters().find("vit_patch_embed.weight"), nullptr);
  VlaInput in = RandomInput(vla, 2, {4, 6});
  VlaOutput out = vla->forward(in);
  EXPECT_EQ(out.actions.sizes(), (std::vector<int64_t>{2, 2, 3}));
  EXPECT_EQ(out.hidden.size(1), vla->sequence_length(6));
  out.actions.sum().backward();
  ExpectGradient(vla, "vit_stem.0.weight", true);
  // a patch size that is not a power of 2, an unknown stem: refused
  c.patch_size = 6;
  EXPECT_THROW(c.Validate(), core::Error);
  c.patch_size = 8;
  c.vit_stem = "resnet";
  EXPECT_THROW(c.Validate(), core::Error);
}

// model.compute = "bfloat16" rounds only the products: the outputs move by rounding, not more;
// back to float32 the model is bit-identical to before; the setting is validated and round-trips
// through the config JSON (a run records it).
TEST(Vla, BfloatProductsChangeOnlyRounding) {
  torch::manual_seed(11);
  ModelConfig c = TiedTiny();
  c.vit_stem = "conv";
  Vla vla(c);
  VlaInput in = RandomInput(vla, 2, {4, 6});
  torch::NoGradGuard no_grad;
  VlaOutput f32 = vla->forward(in);
  vla->set_compute("bfloat16");
  EXPECT_EQ(vla->config().compute, "bfloat16");
  VlaOutput bf = vla->forward(in);
  EXPECT_EQ(bf.actions.scalar_type(), torch::kFloat32);
  EXPECT_EQ(bf.memory.scalar_type(), torch::kFloat32);
  for (const auto& [name, a, b] : {std::tuple{"actions", f32.actions, bf.actions},
                                   std::tuple{"memory", f32.memory, bf.memory},
                                   std::tuple{"keypoints", f32.keypoints, bf.keypoints}}) {
    const double rel = (a - b).abs().max().item<double>() / a.abs().max().item<double>();
    EXPECT_GT(rel, 0.0) << name << ": bfloat16 products changed nothing";
    EXPECT_LE(rel, 0.05) << name << ": worst relative change " << rel;
  }
  vla->set_compute("float32");
  EXPECT_TRUE(torch::equal(vla->forward(in).actions, f32.actions));
  EXPECT_THROW(vla->set_compute("float16"), core::Error);
  c.compute = "int8";
  EXPECT_THROW(c.Validate(), core::Error);
  c.compute = "bfloat16";
  EXPECT_EQ(ModelConfig::FromJson(c.ToJson(), "test").compute, "bfloat16");
}

TEST(Vla, MaskMatchesNaiveConstruction) {
  Vla vla(Tiny(MaskMode::kCustom));
  const ModelConfig& c = vla->config();
  std::vector<int64_t> lens = {3, 5};
  const int64_t T = 5, L = vla->sequence_length(T), HA = c.action_tokens();
  torch::Tensor mask = vla->BuildMask(torch::tensor(lens, torch::kLong), T);
  for (int64_t b = 0; b < 2; ++b) {
    const int64_t ctx = c.prefix_tokens() + c.memory_tokens + lens[b];
    const int64_t stop = ctx + HA;
    for (int64_t r = 0; r < L; ++r)
      for (int64_t col = 0; col < L; ++col) {
        bool allowed = col <= stop;                      // pads blocked
        if (r < ctx && col >= ctx) allowed = false;      // context rows never see action/STOP
        const float v = mask[b][0][r][col].item<float>();
        ASSERT_EQ(allowed, v == 0.0f) << "sample " << b << " row " << r << " col " << col;
        if (!allowed) {
          ASSERT_TRUE(std::isinf(v));
        }
      }
  }
}

// Perturbing the action-placeholder inputs leaves memory read-out and context outputs
// bit-identical with the custom mask, with an exactly zero gradient; with the full mask they
// change.
void CheckGuard(MaskMode mode, bool expect_identical) {
  torch::manual_seed(7);
  Vla vla(Tiny(mode));
  VlaInput in = RandomInput(vla, 2, {4, 6});
  const ModelConfig& c = vla->config();
  const int64_t HA = c.action_tokens(), D = c.width;
  VlaOutput base = vla->forward(in);
  VlaInput perturbed = in;
  perturbed.action_inputs = (torch::randn({2, HA, D}) * 3.0).requires_grad_(true);
  VlaOutput out = vla->forward(perturbed);
  bool memory_same = torch::equal(base.memory, out.memory);
  bool context_same = true;
  for (int64_t b = 0; b < 2; ++b) {
    const int64_t ctx = out.context_length[b].item<int64_t>();
    context_same = context_same && torch::equal(base.hidden[b].slice(0, 0, ctx),
                                                out.hidden[b].slice(0, 0, ctx));
  }
  if (expect_identical) {
    EXPECT_TRUE(memory_same);
    EXPECT_TRUE(context_same);
    // gradient of (memory + context outputs) w.r.t. the action inputs is exactly zero
    torch::Tensor loss = out.memory.sum();
    for (int64_t b = 0; b < 2; ++b)
      loss = loss + out.hidden[b].slice(0, 0, out.context_length[b].item<int64_t>()).pow(2).sum();
    loss.backward();
    EXPECT_EQ(perturbed.action_inputs.grad().abs().max().item<float>(), 0.0f);
  } else {
    EXPECT_FALSE(memory_same);
    EXPECT_FALSE(context_same);
  }
  // the actions themselves always depend on the action inputs
  EXPECT_FALSE(torch::equal(base.actions, out.actions));
}

TEST(Vla, MemoryActionGuardCustomMask) { CheckGuard(MaskMode::kCustom, true); }
TEST(Vla, FullMaskLetsActionsReachMemory) { CheckGuard(MaskMode::kFull, false); }

TEST(Vla, PaddingDoesNotChangeASample) {
  // sample 0 alone vs. sample 0 next to a longer prompt (padded): same outputs
  torch::manual_seed(8);
  Vla vla(Tiny(MaskMode::kCustom));
  VlaInput two = RandomInput(vla, 2, {3, 7});
  VlaInput one = Sample(two, 0, /*text_tokens=*/3);
  VlaOutput a = vla->forward(one), b = vla->forward(two);
  const double err_act = (a.actions[0] - b.actions[0]).abs().max().item<double>();
  const double err_mem = (a.memory[0] - b.memory[0]).abs().max().item<double>();
  EXPECT_LT(err_act, 1e-5) << "worst action difference " << err_act;
  EXPECT_LT(err_mem, 1e-5) << "worst memory difference " << err_mem;
}

TEST(Vla, MemorylessBaselineThroughTheSameCode) {
  torch::manual_seed(9);
  Vla vla(Tiny(MaskMode::kCustom, /*m=*/0));
  VlaInput in = RandomInput(vla, 2, {4, 5});
  VlaOutput out = vla->forward(in);
  EXPECT_EQ(out.memory.size(1), 0);
  EXPECT_EQ(out.actions.sizes(), (std::vector<int64_t>{2, 2, 3}));
}

TEST(Vla, MemoryReadOutDependsOnMemoryInput) {
  torch::manual_seed(10);
  Vla vla(Tiny(MaskMode::kCustom));
  VlaInput in = RandomInput(vla, 1, {4});
  VlaOutput a = vla->forward(in);
  in.memory = in.memory + 1.0;
  VlaOutput b = vla->forward(in);
  EXPECT_FALSE(torch::allclose(a.memory, b.memory));
  EXPECT_FALSE(torch::allclose(a.actions, b.actions));
}

TEST(Vla, LoraMergedForwardEqualsUnmerged) {
  torch::manual_seed(11);
  ModelConfig c = Tiny(MaskMode::kCustom);
  c.lora_rank = 4;
  Vla vla(c);
  {
    torch::NoGradGuard g;
    for (auto& p : vla->named_parameters())
      if (p.key().find("lora_b") != std::string::npos) p.value().normal_(0, 0.1);
  }
  VlaInput in = RandomInput(vla, 2, {4, 6});
  VlaOutput a = vla->forward(in);
  vla->MergeLora();
  VlaOutput b = vla->forward(in);
  const double err = (a.actions - b.actions).abs().max().item<double>();
  EXPECT_LT(err, 1e-4) << "worst |merged - unmerged| action = " << err;
  EXPECT_GT((a.actions).abs().max().item<double>(), 0.0);
}

TEST(Vla, LoraFreezesBaseKeepsHeadsAndMemory) {
  ModelConfig c = Tiny(MaskMode::kCustom);
  c.lora_rank = 2;
  Vla vla(c);
  for (auto& p : vla->named_parameters()) {
    const std::string& n = p.key();
    const bool expect = n.find("lora_") != std::string::npos || n.rfind("head_", 0) == 0 ||
                        n.rfind("proprio", 0) == 0 || n == "memory_init" || n == "action_query";
    EXPECT_EQ(p.value().requires_grad(), expect) << n;
  }
}

// Learned action queries (the from-scratch choice) enter at the placeholder positions, each
// sample's own, and the OFT setting (action_queries = false) leaves exact zeros there.
TEST(Vla, ActionQueriesFillThePlaceholdersOnly) {
  for (bool queries : {true, false}) {
    ModelConfig c = Tiny(MaskMode::kCustom);
    c.action_queries = queries;
    torch::manual_seed(5);
    Vla vla(c);
    VlaInput in = RandomInput(vla, 2, {3, 5});  // different prompt lengths: per-sample positions
    torch::NoGradGuard g;
    VlaOutput out = vla->forward(in);
    const int64_t HA = c.action_tokens();
    torch::Tensor query;
    for (auto& p : vla->named_parameters())
      if (p.key() == "action_query") query = p.value();
    EXPECT_EQ(query.defined(), queries);
    for (int64_t b = 0; b < 2; ++b) {
      const int64_t start = out.context_length[b].item<int64_t>();
      torch::Tensor placeholders = out.inputs[b].slice(0, start, start + HA);
      if (queries)
        EXPECT_TRUE(torch::equal(placeholders, query)) << "sample " << b;
      else
        EXPECT_EQ(placeholders.abs().max().item<float>(), 0.0f) << "sample " << b;
    }
  }
}

// The worst error of `pred` (B, ·) against the explicit MLP head `<head>_norm` (LayerNorm) →
// `<head>1` → GELU → `<head>2` of the mean action-placeholder final state of each sample
// (recomputed from out.hidden, with the sample's own text length), plus `add` (B, D) when given.
double PooledHeadError(Vla& vla, const VlaOutput& out, const std::string& head,
                       const torch::Tensor& pred, const torch::Tensor& add = {}) {
  auto param = [&](const std::string& name) {
    const auto t_params = vla->named_parameters();
    const torch::Tensor* t = t_params.find(name);
    EXPECT_NE(t, nullptr) << name;
    return t ? t->detach() : torch::Tensor();
  };
  const ModelConfig& c = vla->config();
  const int64_t HA = c.action_tokens();
  double worst = 0;
  for (int64_t s = 0; s < pred.size(0); ++s) {
    const int64_t start = out.context_length[s].item<int64_t>();
    torch::Tensor pooled = out.hidden[s].slice(0, start, start + HA).mean(0).detach();
    if (add.defined()) pooled = pooled + add[s];
    torch::Tensor z = torch::layer_norm(pooled, {c.width}, param(head + "_norm.weight"),
                                        param(head + "_norm.bias"));
    z = torch::gelu(torch::matmul(param(head + "1.weight"), z) + param(head + "1.bias"));
    z = torch::matmul(param(head + "2.weight"), z) + param(head + "2.bias");
    worst = std::max(worst, (z - pred[s].detach()).abs().max().item<double>());
  }
  return worst;
}

// The auxiliary goal head: off, nothing is built; on, the actions are bit-identical (the action
// head never reads it), the goal is the MLP of the mean action-placeholder state (explicit
// reference), and its gradient reaches the vision stem but not the action head.
TEST(Vla, GoalHeadReadsThePlaceholdersAndLeavesActionsAlone) {
  ModelConfig c = Tiny(MaskMode::kCustom);
  torch::manual_seed(9);
  Vla plain(c);
  c.goal_head = true;
  torch::manual_seed(9);
  Vla with_goal(c);
  torch::manual_seed(10);
  VlaInput in = RandomInput(plain, 2, {3, 5});
  VlaOutput a = plain->forward(in);
  VlaOutput b = with_goal->forward(in);
  EXPECT_FALSE(a.goal.defined());
  ASSERT_TRUE(b.goal.defined());
  EXPECT_EQ(b.goal.sizes(), (std::vector<int64_t>{2, 3}));
  EXPECT_TRUE(torch::equal(a.actions, b.actions)) << "the goal head changed the actions";
  EXPECT_TRUE(torch::equal(a.memory, b.memory));
  const double worst = PooledHeadError(with_goal, b, "head_goal", b.goal);
  EXPECT_LT(worst, 1e-5) << "goal head against the explicit reference, worst error " << worst;
  b.goal.sum().backward();
  ExpectGradient(with_goal, "vit_patch_embed.weight", true);
  ExpectGradient(with_goal, "head_out.weight", false);
}

// goal_reads_memory: zero-initialised, the goal, actions and memory are those of the model
// without it; with its weights set, the goal head's input is the pooled placeholder state plus
// Linear(m·D, D) of the per-token LayerNorm of the memory read (explicit reference), its
// gradient reaches that layer, and the memory read alone changes the goal.
TEST(Vla, GoalReadsMemoryAddsTheMemoryReadToTheGoalHeadsInput) {
  ModelConfig c = Tiny(MaskMode::kCustom);
  c.goal_head = true;
  torch::manual_seed(9);
  Vla plain(c);
  c.goal_reads_memory = true;
  c.Validate();
  torch::manual_seed(9);
  Vla with_mem(c);
  torch::manual_seed(10);
  VlaInput in = RandomInput(with_mem, 2, {3, 5});
  VlaOutput a = plain->forward(in), b = with_mem->forward(in);
  EXPECT_TRUE(torch::equal(a.goal, b.goal) && torch::equal(a.actions, b.actions) &&
              torch::equal(a.memory, b.memory))
      << "zero-initialised, the memory read changed the model";
  auto param = [&](const std::string& name) { return *with_mem->named_parameters().find(name); };
  {
    torch::NoGradGuard no_grad;
    param("head_goal_mem.weight").normal_(0, 0.05);
    param("head_goal_mem.bias").normal_(0, 0.1);
    param("head_goal_mem_norm.weight").normal_(1, 0.2);
  }
  VlaOutput o = with_mem->forward(in);
  const int64_t D = c.width;
  torch::Tensor add = torch::stack(
      {torch::matmul(param("head_goal_mem.weight").detach(),
                     torch::layer_norm(in.memory[0], {D}, param("head_goal_mem_norm.weight").detach(),
                                       param("head_goal_mem_norm.bias").detach())
                         .reshape({-1})) + param("head_goal_mem.bias").detach(),
       torch::matmul(param("head_goal_mem.weight").detach(),
                     torch::layer_norm(in.memory[1], {D}, param("head_goal_mem_norm.weight").detach(),
                                       param("head_goal_mem_norm.bias").detach())
                         .reshape({-1})) + param("head_goal_mem.bias").detach()});
  const double worst = PooledHeadError(with_mem, o, "head_goal", o.goal, add);
  EXPECT_LT(worst, 1e-5) << "goal head with the memory read against the explicit reference, worst "
                         << worst;
  EXPECT_GT((o.goal - a.goal).abs().max().item<double>(), 1e-4);
  EXPECT_TRUE(torch::equal(o.actions, a.actions)) << "the goal's memory read changed the actions";
  o.goal.sum().backward();
  ExpectGradient(with_mem, "head_goal_mem.weight", true);
  ModelConfig bad = c;
  bad.memory_tokens = 0;
  EXPECT_THROW(bad.Validate(), core::Error);
  bad = c;
  bad.goal_head = false;
  EXPECT_THROW(bad.Validate(), core::Error);
}

// goal_pointer: the goal is the softmax-weighted mean of the object head's places under the
// goal head's K logits (explicit reference), and the places are detached in it (the goal's
// gradient reaches no keypoint map). goal_to_action: with its input layer zeroed the actions are
// bit-identical to the model without it (it is registered last, so the rest starts the same);
// then the actions depend on the goal head (perturbing head_goal2 changes them), which they
// never do without it. Hard goal decoding (set_hard_goal) steers to the argmax object. The config
// checks.
TEST(Vla, GoalPointerAndGoalToAction) {
  ModelConfig c = TiedTiny();
  c.goal_head = true;
  c.goal_pointer = true;
  c.Validate();
  torch::manual_seed(31);
  Vla pointer(c);
  torch::manual_seed(32);
  VlaInput in = RandomInput(pointer, 2, {3, 5});
  VlaOutput out = pointer->forward(in);
  ASSERT_TRUE(out.goal_weights.defined());
  EXPECT_EQ(out.goal_weights.sizes(), (std::vector<int64_t>{2, 3}));
  const auto w2_params = pointer->named_parameters();
  const torch::Tensor* w2 = w2_params.find("head_goal2.weight");
  ASSERT_NE(w2, nullptr);
  EXPECT_EQ(w2->size(0), 3) << "one logit per object slot";
  double worst = 0;
  for (int64_t s = 0; s < 2; ++s) {
    EXPECT_NEAR(out.goal_weights[s].sum().item<double>(), 1.0, 1e-6);
    for (int64_t d = 0; d < 3; ++d) {
      double ref = 0;
      for (int64_t k = 0; k < 3; ++k)
        ref += out.goal_weights[s][k].item<double>() * out.objects[s][k][d].item<double>();
      worst = std::max(worst, std::abs(ref - out.goal[s][d].item<double>()));
    }
  }
  EXPECT_LT(worst, 1e-5) << "pointer goal against Σ softmax · places, worst error " << worst;
  torch::Tensor g = torch::autograd::grad({out.goal.sum()}, {out.keypoints}, {}, true, false, true)[0];
  EXPECT_TRUE(!g.defined() || g.abs().max().item<double>() == 0.0)
      << "the goal's gradient reached the keypoint maps through the places";

  // hard goal decoding: the place of the argmax object, the weights unchanged
  pointer->set_hard_goal(true);
  VlaOutput hard = pointer->forward(in);
  pointer->set_hard_goal(false);
  EXPECT_TRUE(torch::equal(hard.goal_weights, out.goal_weights));
  for (int64_t s = 0; s < 2; ++s) {
    const int64_t k = out.goal_weights[s].argmax().item<int64_t>();
    EXPECT_TRUE(torch::equal(hard.goal[s], out.objects[s][k])) << "sample " << s << ", object " << k;
  }
  EXPECT_TRUE(torch::equal(pointer->forward(in).goal, out.goal)) << "hard decoding stayed on";
  Vla no_pointer(TiedTiny());
  EXPECT_THROW(no_pointer->set_hard_goal(true), core::Error);

  c.goal_to_action = true;
  c.Validate();
  torch::manual_seed(31);
  Vla steer(c);
  {
    torch::NoGradGuard no_grad;
    for (auto& p : steer->named_parameters())
      if (p.key().rfind("head_goal_in.", 0) == 0) p.value().zero_();
  }
  VlaOutput zeroed = steer->forward(in);
  EXPECT_TRUE(torch::equal(zeroed.actions, out.actions)) << "a zero goal input changed the actions";
  {
    torch::NoGradGuard no_grad;
    for (auto& p : steer->named_parameters())
      if (p.key().rfind("head_goal_in.", 0) == 0) p.value().normal_(0, 0.5);
  }
  VlaOutput before = steer->forward(in);
  VlaOutput plain_before = pointer->forward(in);
  {
    torch::NoGradGuard no_grad;
    for (Vla* v : {&steer, &pointer})
      for (auto& p : (*v)->named_parameters())
        if (p.key() == "head_goal2.bias") p.value().add_(torch::tensor({3.0f, -3.0f, 0.0f}));
  }
  VlaOutput after = steer->forward(in), plain_after = pointer->forward(in);
  EXPECT_GT((after.actions - before.actions).abs().max().item<double>(), 1e-4)
      << "with goal_to_action the actions must follow the goal head";
  EXPECT_TRUE(torch::equal(plain_after.actions, plain_before.actions))
      << "without goal_to_action the goal head must not touch the actions";

  ModelConfig bad = c;
  bad.goal_head = false;
  EXPECT_THROW(bad.Validate(), core::Error);
  bad = c;
  bad.goal_pointer = true;
  bad.object_slots = 0;
  bad.object_tied_keypoints = false;
  EXPECT_THROW(bad.Validate(), core::Error);
}

// The cue head: its logits are the explicit MLP of the mean action-placeholder state; it leaves
// the actions and the memory bit-identical; with goal_pointer and no cue head the pointer's
// logits serve (their softmax is goal_weights).
TEST(Vla, CueHeadReadsThePooledActionStates) {
  ModelConfig c = Tiny(MaskMode::kCustom);
  torch::manual_seed(41);
  Vla plain(c);
  c.cue_classes = 4;
  c.Validate();
  torch::manual_seed(41);
  Vla cue(c);
  torch::manual_seed(42);
  VlaInput in = RandomInput(cue, 2, {3, 5});
  VlaOutput a = plain->forward(in), b = cue->forward(in);
  EXPECT_FALSE(a.cue_logits.defined());
  ASSERT_TRUE(b.cue_logits.defined());
  EXPECT_EQ(b.cue_logits.sizes(), (std::vector<int64_t>{2, 4}));
  EXPECT_TRUE(torch::equal(a.actions, b.actions) && torch::equal(a.memory, b.memory))
      << "the cue head changed the actions or the memory";
  const double worst = PooledHeadError(cue, b, "head_cue", b.cue_logits);
  EXPECT_LT(worst, 1e-5) << "cue logits against the explicit head, worst error " << worst;

  ModelConfig p = TiedTiny();
  p.goal_head = true;
  p.goal_pointer = true;
  torch::manual_seed(43);
  Vla pointer(p);
  VlaOutput o = pointer->forward(RandomInput(pointer, 2, {3, 5}));
  ASSERT_TRUE(o.cue_logits.defined());
  EXPECT_LT((torch::softmax(o.cue_logits, 1) - o.goal_weights).abs().max().item<double>(), 1e-6);
  ModelConfig bad = c;
  bad.cue_classes = 1;
  EXPECT_THROW(bad.Validate(), core::Error);
  bad.cue_classes = -2;
  EXPECT_THROW(bad.Validate(), core::Error);
}

// The auxiliary object head: on, the actions and the memory are bit-identical; each object's
// keypoint in each image is the explicit softmax-weighted mean of the patch centres, and its
// place the MLP of the keypoints and the proprio state; perturbing the action placeholders
// leaves it bit-identical (it reads context rows only, which the guard shields); its gradient
// reaches the vision stem but not the action head.
TEST(Vla, ObjectHeadIsASoftArgmaxOverEachImageAndLeavesActionsAlone) {
  ModelConfig c = Tiny(MaskMode::kCustom);
  torch::manual_seed(9);
  Vla plain(c);
  c.object_slots = 3;
  torch::manual_seed(9);
  Vla with_obj(c);
  torch::manual_seed(10);
  VlaInput in = RandomInput(plain, 2, {3, 5});
  VlaOutput a = plain->forward(in);
  VlaOutput b = with_obj->forward(in);
  EXPECT_FALSE(a.objects.defined());
  ASSERT_TRUE(b.objects.defined());
  EXPECT_EQ(b.objects.sizes(), (std::vector<int64_t>{2, 3, 3}));
  EXPECT_EQ(b.object_keypoints.sizes(), (std::vector<int64_t>{2, 3, c.num_images(), 2}));
  EXPECT_TRUE(torch::equal(a.actions, b.actions)) << "the object head changed the actions";
  EXPECT_TRUE(torch::equal(a.memory, b.memory));
  auto param = [&](const std::string& name) {
    const auto t_params = with_obj->named_parameters();
    const torch::Tensor* t = t_params.find(name);
    EXPECT_NE(t, nullptr) << name;
    return t ? t->detach() : torch::Tensor();
  };
  const int64_t g = c.image_size / c.patch_size, np = g * g, P = c.prefix_tokens();
  double worst = 0;
  for (int64_t s = 0; s < 2; ++s)
    for (int64_t k = 0; k < 3; ++k) {
      std::vector<double> coords;
      for (int64_t img = 0; img < c.num_images(); ++img) {
        std::vector<double> score(static_cast<size_t>(np));
        double top = -1e30, total = 0, u = 0, v = 0;
        for (int64_t j = 0; j < np; ++j) {  // explicit loop over this image's patches
          torch::Tensor h = torch::layer_norm(b.hidden[s][1 + img * np + j].detach(), {c.width},
                                              param("head_obj_norm.weight"),
                                              param("head_obj_norm.bias"));
          score[size_t(j)] = (torch::dot(param("head_obj_score.weight")[k], h) +
                              param("head_obj_score.bias")[k]).item<double>();
          top = std::max(top, score[size_t(j)]);
        }
        for (int64_t j = 0; j < np; ++j) total += std::exp(score[size_t(j)] - top);
        for (int64_t j = 0; j < np; ++j) {
          const double w = std::exp(score[size_t(j)] - top) / total;
          u += w * ((double(j % g) + 0.5) / double(g) * 2 - 1);  // column
          v += w * ((double(j / g) + 0.5) / double(g) * 2 - 1);  // row
        }
        worst = std::max(worst, std::abs(u - b.object_keypoints[s][k][img][0].item<double>()));
        worst = std::max(worst, std::abs(v - b.object_keypoints[s][k][img][1].item<double>()));
        coords.push_back(u);
        coords.push_back(v);
      }
      torch::Tensor z = torch::cat({torch::tensor(coords, torch::kFloat32), b.hidden[s][P - 1].detach()});
      z = torch::gelu(torch::matmul(param("head_obj1.weight"), z) + param("head_obj1.bias"));
      z = torch::matmul(param("head_obj2.weight"), z) + param("head_obj2.bias");
      worst = std::max(worst, (z - b.objects[s][k].detach()).abs().max().item<double>());
    }
  EXPECT_LT(worst, 1e-5) << "object head against the explicit reference, worst error " << worst;

  VlaInput poked = in;
  poked.action_inputs = torch::randn({2, c.action_tokens(), c.width});
  EXPECT_TRUE(torch::equal(with_obj->forward(poked).objects, b.objects))
      << "the object head sees the action placeholders";

  b.objects.sum().backward();
  ExpectGradient(with_obj, "vit_patch_embed.weight", true);
  ExpectGradient(with_obj, "head_out.weight", false);
}

// Keypoint tokens: each keypoint is the spatial soft-argmax of its conv map (an explicit loop
// over the pixels), each token is RMSNorm(MLP(x, y) + identity) at its place after the vision
// tokens, the object head then reads the keypoints, and none of it sees the action
// placeholders. Under LoRA the keypoint encoder trains fully.
TEST(Vla, KeypointsAreASpatialSoftArgmaxOfTheirMaps) {
  struct Case { bool presence, pooled; int stride; };
  for (auto [presence, pooled, stride] :
       {Case{false, false, 2}, {true, false, 4}, {false, true, 2}, {true, true, 4}}) {
  SCOPED_TRACE(fmt::format("keypoint_presence {}, keypoint_features {}, keypoint_stride {}",
                           presence, pooled, stride));
  ModelConfig c = Tiny(MaskMode::kCustom);
  c.keypoint_presence = presence;
  c.keypoint_features = pooled;
  c.keypoint_stride = stride;
  c.keypoints = 3;
  c.keypoint_channels = 4;
  c.keypoint_temperature = 3;
  c.object_slots = 2;
  torch::manual_seed(12);
  Vla vla(c);
  torch::manual_seed(13);
  VlaInput in = RandomInput(vla, 2, {3, 5});
  VlaOutput out = vla->forward(in);
  const int64_t N = c.num_images(), C = c.keypoints, np = c.patches_per_image(), D = c.width;
  ASSERT_TRUE(out.keypoints.defined());
  EXPECT_EQ(out.keypoints.sizes(), (std::vector<int64_t>{2, N, C, 2}));
  EXPECT_EQ(c.prefix_tokens(), 1 + N * np + N * C + 1);
  EXPECT_EQ(out.hidden.size(1), vla->sequence_length(5));
  auto param = [&](const std::string& name) {
    const auto t_params = vla->named_parameters();
    const torch::Tensor* t = t_params.find(name);
    EXPECT_NE(t, nullptr) << name;
    return t ? t->detach() : torch::Tensor();
  };
  auto conv = [&](const torch::Tensor& x, const std::string& name, int64_t stride, int64_t pad) {
    return torch::conv2d(x, param(name + ".weight"), param(name + ".bias"), stride, pad);
  };
  double worst = 0;
  for (int64_t s = 0; s < 2; ++s)
    for (int64_t img = 0; img < N; ++img) {
      torch::Tensor x = (in.images[s][img].unsqueeze(0) - 0.5) / 0.5;
      const torch::Tensor hid =
          torch::relu(conv(torch::relu(conv(x, "kp_conv1", stride, 2)), "kp_conv2", 1, 1))[0];
      x = conv(hid.unsqueeze(0), "kp_conv3", 1, 1)[0];
      const int64_t h = x.size(1), w = x.size(2);
      ASSERT_EQ(h, c.image_size / stride);
      x = x * 3.0;  // the initial inverse temperature
      for (int64_t k = 0; k < C; ++k) {
        double top = -1e30, total = 0, kx = 0, ky = 0, peak = 0;
        torch::Tensor pooled_ref = torch::zeros({c.keypoint_channels}, torch::kDouble);
        for (int64_t i = 0; i < h; ++i)
          for (int64_t j = 0; j < w; ++j) top = std::max(top, x[k][i][j].item<double>());
        for (int64_t i = 0; i < h; ++i)
          for (int64_t j = 0; j < w; ++j) {
            const double e = std::exp(x[k][i][j].item<double>() - top);
            total += e;
            peak = std::max(peak, e);
            if (pooled) pooled_ref += e * hid.select(1, i).select(1, j).to(torch::kDouble);
            kx += e * ((double(j) + 0.5) / double(w) * 2 - 1);
            ky += e * ((double(i) + 0.5) / double(h) * 2 - 1);
          }
        worst = std::max(worst, std::abs(kx / total - out.keypoints[s][img][k][0].item<double>()));
        worst = std::max(worst, std::abs(ky / total - out.keypoints[s][img][k][1].item<double>()));
        for (int64_t i = 0; i < h; i += 3)  // the maps' log-softmax (VlaOutput::keypoint_log_probs)
          for (int64_t j = 0; j < w; j += 3)
            worst = std::max(worst, std::abs(x[k][i][j].item<double>() - top - std::log(total) -
                                             out.keypoint_log_probs[s][img][k][i][j].item<double>()));
        torch::Tensor features = out.keypoints[s][img][k].detach();
        if (presence) {  // log(h·w·max p) / log(h·w)
          const double ref = std::log(double(h * w) * peak / total) / std::log(double(h * w));
          const double got = out.keypoint_presence[s][img][k].item<double>();
          worst = std::max(worst, std::abs(ref - got));
          features = torch::cat({features, torch::tensor({float(got)})});
        } else {
          EXPECT_FALSE(out.keypoint_presence.defined());
        }
        if (pooled) {  // the hidden features averaged under the map's softmax weights
          features = torch::cat({features, (pooled_ref / total).to(torch::kFloat)});
          EXPECT_EQ(c.keypoint_inputs(), features.size(0));
        }
        // its token, at 1 + N·np + img·C + k in the backbone's input
        torch::Tensor t = torch::matmul(param("kp_tok1.weight"), features) + param("kp_tok1.bias");
        t = torch::matmul(param("kp_tok2.weight"), torch::gelu(t)) + param("kp_tok2.bias");
        t = t + param("kp_id")[img * C + k];
        t = t / torch::sqrt(t.pow(2).mean() + c.norm_eps) * param("kp_norm.weight");
        worst = std::max(worst, (t - out.inputs[s][1 + N * np + img * C + k].detach()).abs().max().item<double>());
      }
    }
  for (int64_t s = 0; s < 2; ++s) {  // the object head: one MLP over all keypoints + proprio
    torch::Tensor z = torch::cat({out.keypoints[s].reshape({-1}).detach(),
                                  out.hidden[s][c.prefix_tokens() - 1].detach()});
    z = torch::gelu(torch::matmul(param("head_obj1.weight"), z) + param("head_obj1.bias"));
    z = torch::matmul(param("head_obj2.weight"), z) + param("head_obj2.bias");
    worst = std::max(worst, (z.view({2, 3}) - out.objects[s].detach()).abs().max().item<double>());
  }
  EXPECT_LT(worst, 1e-5) << "keypoints, their tokens and the object head against the explicit "
                            "reference, worst error " << worst;

  VlaInput poked = in;
  poked.action_inputs = torch::randn({2, c.action_tokens(), D});
  VlaOutput p = vla->forward(poked);
  EXPECT_TRUE(torch::equal(p.objects, out.objects)) << "the object head sees the placeholders";
  EXPECT_TRUE(torch::equal(p.memory, out.memory)) << "the memory sees the placeholders";

  out.keypoints.sum().backward();
  ExpectGradient(vla, "kp_conv1.weight", true);

  c.lora_rank = 2;
  Vla lora(c);
  for (auto& q : lora->named_parameters()) {
    if (q.key().rfind("kp_", 0) == 0) {
      EXPECT_TRUE(q.value().requires_grad()) << q.key();
    }
  }
  c.keypoints = -1;
  EXPECT_THROW(c.Validate(), core::Error);
  c.keypoints = 3;
  for (int bad : {0, 3, 8}) {  // 3 does not divide 8; 8 would skip pixels under the 5×5 kernel
    c.keypoint_stride = bad;
    EXPECT_THROW(c.Validate(), core::Error) << "keypoint_stride " << bad;
  }
  }
}

// object_tied_keypoints: slot k is the shared MLP of keypoint k's (x, y) in every image and the
// proprio token's state, so map k is told directly where object k is; maps beyond the slots
// feed the backbone only.
TEST(Vla, TiedObjectHeadReadsKeypointKForSlotK) {
  ModelConfig c = TiedTiny();
  c.Validate();
  torch::manual_seed(21);
  Vla vla(c);
  torch::manual_seed(22);
  VlaInput in = RandomInput(vla, 2, {3, 5});
  VlaOutput out = vla->forward(in);
  const int64_t N = c.num_images(), K = c.object_slots, P = c.prefix_tokens();
  ASSERT_TRUE(out.objects.defined());
  EXPECT_EQ(out.objects.sizes(), (std::vector<int64_t>{2, K, 3}));
  EXPECT_EQ(out.object_keypoints.sizes(), (std::vector<int64_t>{2, K, N, 2}));
  auto param = [&](const std::string& name) { return vla->named_parameters()[name].detach(); };
  double worst = 0;
  for (int64_t s = 0; s < 2; ++s)
    for (int64_t k = 0; k < K; ++k) {
      std::vector<float> coords;
      for (int64_t img = 0; img < N; ++img)
        for (int64_t xy = 0; xy < 2; ++xy) {
          coords.push_back(out.keypoints[s][img][k][xy].item<float>());
          worst = std::max(worst, std::abs(double(coords.back()) -
                                           out.object_keypoints[s][k][img][xy].item<double>()));
        }
      torch::Tensor z = torch::cat({torch::tensor(coords), out.hidden[s][P - 1].detach()});
      z = torch::gelu(torch::matmul(param("head_obj1.weight"), z) + param("head_obj1.bias"));
      z = torch::matmul(param("head_obj2.weight"), z) + param("head_obj2.bias");
      worst = std::max(worst, (z - out.objects[s][k].detach()).abs().max().item<double>());
    }
  EXPECT_LT(worst, 1e-5) << "tied object head against the explicit reference, worst error " << worst;
  // the head's gradient reaches map 1's keypoints only (the tokens are built from the maps'
  // features, not from this slice, so this is the head's path alone)
  const torch::Tensor g =
      torch::autograd::grad({out.objects.select(1, 1).sum()}, {out.keypoints})[0];
  for (int64_t k = 0; k < c.keypoints; ++k) {
    const double norm = g.select(2, k).abs().sum().item<double>();
    if (k == 1) EXPECT_GT(norm, 0) << "slot 1 does not reach map 1";
    else EXPECT_EQ(norm, 0) << "slot 1 reaches map " << k;
  }

  c.keypoints = 2;  // fewer maps than slots
  EXPECT_THROW(c.Validate(), core::Error);
  c.keypoints = 4;
  c.object_slots = 0;
  EXPECT_THROW(c.Validate(), core::Error);
}

// vision_norm: the backbone's input at the vision positions is the plain model's projected
// tokens at unit RMS (gain 1 at initialisation), every other input position unchanged.
TEST(Vla, VisionNormPutsTheVisionTokensAtUnitScale) {
  ModelConfig c = Tiny(MaskMode::kCustom);
  torch::manual_seed(9);
  Vla plain(c);
  c.vision_norm = true;
  torch::manual_seed(9);
  Vla normed(c);
  ASSERT_NE(normed->named_parameters().find("vision_norm.weight"), nullptr);
  torch::manual_seed(10);
  VlaInput in = RandomInput(plain, 2, {3, 5});
  torch::Tensor a = plain->forward(in).inputs.detach(), b = normed->forward(in).inputs.detach();
  const int64_t P = c.prefix_tokens();
  torch::Tensor va = a.slice(1, 1, P - 1), vb = b.slice(1, 1, P - 1);
  torch::Tensor ref = va / torch::sqrt(va.pow(2).mean(-1, true) + c.norm_eps);
  const double worst = (vb - ref).abs().max().item<double>();
  EXPECT_LT(worst, 1e-5) << "normed vision tokens against x / rms(x), worst error " << worst;
  EXPECT_NEAR(vb.pow(2).mean(-1).mean().item<double>(), 1.0, 1e-3);
  EXPECT_LT(va.pow(2).mean().sqrt().item<double>(), 0.5) << "the plain projector is small";
  EXPECT_TRUE(torch::equal(a.slice(1, P - 1), b.slice(1, P - 1))) << "other positions changed";
  EXPECT_TRUE(torch::equal(a.slice(1, 0, 1), b.slice(1, 0, 1)));
}

// model.readout_norm = "batch": in training, the action head's input (the read-out rows of every
// sample and chunk step) and the goal head's input are standardised across the batch, and the
// running statistics follow them (momentum 0.1, unbiased variance); in evaluation the running
// statistics are used, so a sample's actions no longer depend on the rest of the batch; the
// statistics travel with the weights.
TEST(Vla, BatchReadoutNormUsesTheBatchInTrainingAndRunningStatisticsInEvaluation) {
  ModelConfig c = Tiny(MaskMode::kCustom);
  c.goal_head = true;
  c.readout_norm = "batch";
  torch::manual_seed(9);
  Vla vla(c);
  torch::manual_seed(10);
  VlaInput in = RandomInput(vla, 4, {3, 5, 2, 4});
  VlaOutput out = vla->forward(in);  // a fresh module is in training mode
  const int64_t B = 4, HA = c.action_tokens();
  std::vector<torch::Tensor> rows, pooled;
  for (int64_t s = 0; s < B; ++s) {
    const int64_t start = out.context_length[s].item<int64_t>();  // the read-out is one left
    rows.push_back(out.hidden[s].slice(0, start - 1, start - 1 + HA).reshape({c.chunk, -1}));
    pooled.push_back(out.hidden[s].slice(0, start, start + HA).mean(0));
  }
  const torch::Tensor x = torch::cat(rows, 0).detach(), g = torch::stack(pooled, 0).detach();
  auto state = [&](const std::string& name) {
    const auto named = NamedState(*vla);
    auto it = named.find(name);
    EXPECT_NE(it, named.end()) << name;
    return it == named.end() ? torch::Tensor() : it->second.detach().clone();
  };
  double worst = 0;
  auto track = [&](const torch::Tensor& a, const torch::Tensor& b) {
    worst = std::max(worst, (a - b).abs().max().item<double>());
  };
  track(state("head_in_norm.running_mean"), 0.1 * x.mean(0));
  track(state("head_in_norm.running_var"), 0.9 + 0.1 * x.var(0, /*unbiased=*/true));
  track(state("head_goal_norm.running_mean"), 0.1 * g.mean(0));
  track(state("head_goal_norm.running_var"), 0.9 + 0.1 * g.var(0, /*unbiased=*/true));
  EXPECT_LT(worst, 1e-5) << "running statistics against the batch's, worst error " << worst;
  auto goal = [&](const torch::Tensor& mean, const torch::Tensor& var) {
    torch::Tensor z = (g - mean) / torch::sqrt(var + 1e-5) * state("head_goal_norm.weight") +
                      state("head_goal_norm.bias");
    z = torch::gelu(torch::linear(z, state("head_goal1.weight"), state("head_goal1.bias")));
    return torch::linear(z, state("head_goal2.weight"), state("head_goal2.bias"));
  };
  worst = 0;
  track(goal(g.mean(0), g.var(0, /*unbiased=*/false)), out.goal.detach());
  EXPECT_LT(worst, 1e-5) << "training goal head against the batch standardisation, worst error "
                         << worst;

  vla->eval();
  torch::NoGradGuard no_grad;
  const torch::Tensor running = state("head_in_norm.running_mean");
  VlaOutput ev = vla->forward(in);
  worst = 0;
  track(goal(state("head_goal_norm.running_mean"), state("head_goal_norm.running_var")), ev.goal);
  EXPECT_LT(worst, 1e-5) << "evaluation goal head against the running statistics, worst error "
                         << worst;
  EXPECT_TRUE(torch::equal(state("head_in_norm.running_mean"), running))
      << "evaluation moved the running statistics";
  worst = 0;
  for (int64_t s = 0; s < B; ++s) track(vla->forward(Sample(in, s)).actions[0], ev.actions[s]);
  EXPECT_LT(worst, 1e-5) << "evaluation: a sample alone against in its batch, worst error "
                         << worst;

  const std::string path = ::testing::TempDir() + "/batch_readout.safetensors";
  SaveModule(*vla, path);
  torch::manual_seed(11);
  Vla loaded(c);
  LoadModule(*loaded, path);
  loaded->eval();
  EXPECT_TRUE(torch::equal(loaded->forward(in).actions, ev.actions)) << "statistics not saved";
  std::remove(path.c_str());
}

TEST(ApplyReset, InitReceivesGradientOnlyFromResetSlots) {
  torch::Tensor init = torch::randn({2, 4}).requires_grad_(true);
  torch::Tensor mem = torch::randn({3, 2, 4}).requires_grad_(true);
  torch::Tensor is_first = torch::tensor({1, 0, 1}, torch::kUInt8);
  torch::Tensor out = ApplyReset(mem, is_first, init.unsqueeze(0).expand({3, 2, 4}));
  torch::Tensor w = torch::arange(3, torch::kFloat32).view({3, 1, 1}) + 1;  // slot weights 1, 2, 3
  (out * w).sum().backward();
  // init gets 1 + 3 (slots 0 and 2), mem gets gradient only at slot 1
  EXPECT_TRUE(torch::allclose(init.grad(), torch::full({2, 4}, 4.0f)));
  EXPECT_EQ(mem.grad()[0].abs().sum().item<float>(), 0.0f);
  EXPECT_EQ(mem.grad()[2].abs().sum().item<float>(), 0.0f);
  EXPECT_TRUE(torch::allclose(mem.grad()[1], torch::full({2, 4}, 2.0f)));
}

}  // namespace
}  // namespace muvla::model
