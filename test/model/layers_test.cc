// Layers against slow, obvious references: attention by explicit loops, RoPE and RMSNorm by
// hand-computed values, LoRA merged vs unmerged, finite-difference gradients in double.
#include "model/layers.h"

#include <cmath>
#include <limits>

#include <gtest/gtest.h>

namespace muvla::model {
namespace {

double MaxAbsDiff(const torch::Tensor& a, const torch::Tensor& b) {
  return (a.to(torch::kFloat64) - b.to(torch::kFloat64)).abs().max().item<double>();
}

TEST(Attention, MatchesExplicitLoopsWithMask) {
  torch::manual_seed(1);
  const int64_t B = 2, h = 3, L = 5, dh = 4;
  torch::Tensor q = torch::randn({B, h, L, dh}, torch::kFloat64);
  torch::Tensor k = torch::randn({B, h, L, dh}, torch::kFloat64);
  torch::Tensor v = torch::randn({B, h, L, dh}, torch::kFloat64);
  torch::Tensor mask = torch::zeros({B, 1, L, L}, torch::kFloat64);
  mask.index_put_({0, 0, 1, 3}, -std::numeric_limits<double>::infinity());
  mask.index_put_({1, 0, 4, 0}, -std::numeric_limits<double>::infinity());
  torch::Tensor fast = Attention(q, k, v, mask);
  torch::Tensor ref = torch::zeros_like(fast);
  auto qa = q.accessor<double, 4>(), ka = k.accessor<double, 4>(), va = v.accessor<double, 4>();
  auto ma = mask.accessor<double, 4>();
  auto ra = ref.accessor<double, 4>();
  for (int64_t b = 0; b < B; ++b)
    for (int64_t hh = 0; hh < h; ++hh)
      for (int64_t i = 0; i < L; ++i) {
        std::vector<double> s(L);
        double mx = -1e300;
        for (int64_t j = 0; j < L; ++j) {
          double dot = 0;
          for (int64_t d = 0; d < dh; ++d) dot += qa[b][hh][i][d] * ka[b][hh][j][d];
          s[j] = dot / std::sqrt(double(dh)) + ma[b][0][i][j];
          mx = std::max(mx, s[j]);
        }
        double z = 0;
        for (int64_t j = 0; j < L; ++j) z += (s[j] = std::exp(s[j] - mx));
        for (int64_t d = 0; d < dh; ++d) {
          double acc = 0;
          for (int64_t j = 0; j < L; ++j) acc += s[j] / z * va[b][hh][j][d];
          ra[b][hh][i][d] = acc;
        }
      }
  const double err = MaxAbsDiff(fast, ref);
  EXPECT_LT(err, 1e-12) << "worst |fast - reference| = " << err;
}

TEST(Rope, HandComputedValues) {
  // dh = 4, theta = 100: inv freq = [1, 100^-0.5 = 0.1]; position 2 angles = [2, 0.2]
  torch::Tensor x = torch::tensor({1.0, 2.0, 3.0, 4.0}, torch::kFloat64).view({1, 1, 1, 4});
  torch::Tensor x3 = torch::zeros({1, 1, 3, 4}, torch::kFloat64);
  x3.index_put_({0, 0, 2}, x.view({4}));
  torch::Tensor out = ApplyRope(x3, 100.0).index({0, 0, 2});
  const double a0 = 2.0, a1 = 0.2;
  // pairs (x0, x2) rotate by a0, (x1, x3) by a1
  const double expect[4] = {1 * std::cos(a0) - 3 * std::sin(a0), 2 * std::cos(a1) - 4 * std::sin(a1),
                            3 * std::cos(a0) + 1 * std::sin(a0), 4 * std::cos(a1) + 2 * std::sin(a1)};
  for (int i = 0; i < 4; ++i) EXPECT_NEAR(out[i].item<double>(), expect[i], 1e-6) << "dim " << i;
  // position 0 is the identity
  EXPECT_LT(MaxAbsDiff(ApplyRope(x, 100.0), x), 1e-12);
}

TEST(RmsNorm, HandComputedValues) {
  RmsNorm norm(4, 0.0);
  torch::Tensor x = torch::tensor({1.0f, 2.0f, 3.0f, 4.0f}).view({1, 4});
  torch::Tensor y = norm(x);
  const double rms = std::sqrt((1 + 4 + 9 + 16) / 4.0);
  for (int i = 0; i < 4; ++i) EXPECT_NEAR(y[0][i].item<double>(), (i + 1) / rms, 1e-6);
}

TEST(LoraLinear, MergedEqualsUnmerged) {
  torch::manual_seed(3);
  LoraLinear lin(LoraLinearOptions(16, 8).rank(4).alpha(8));
  {
    torch::NoGradGuard g;
    lin->lora_b.normal_(0, 0.5);  // B = 0 at init would make the check trivial
  }
  torch::Tensor x = torch::randn({5, 16});
  torch::Tensor unmerged = lin(x);
  lin->Merge();
  torch::Tensor merged = lin(x);
  const double err = MaxAbsDiff(unmerged, merged);
  EXPECT_LT(err, 1e-5) << "worst |merged - unmerged| = " << err;
  // the adapter must matter, or the comparison above proves nothing
  torch::Tensor base_only = torch::nn::functional::linear(
      x, lin->weight - torch::matmul(lin->lora_b, lin->lora_a) * lin->scaling(), lin->bias);
  EXPECT_GT(MaxAbsDiff(unmerged, base_only), 1e-2);
}

// Mixed precision: the product's operands are rounded to bfloat16 and nothing else is. So the
// result equals float32 arithmetic on the rounded operands (exact products of 8-bit mantissas,
// float32 accumulation) up to the accumulation order, and the gradient reaches the float32 weight.
TEST(LoraLinear, BfloatProductsRoundOnlyTheOperands) {
  torch::manual_seed(3);
  LoraLinear lin(LoraLinearOptions(48, 24).rank(4));
  torch::NoGradGuard no_grad_init;
  lin->lora_b.normal_();  // a live adapter
  lin->compute = torch::kBFloat16;
  torch::Tensor x = torch::randn({5, 48});
  auto round = [](const torch::Tensor& t) { return t.to(torch::kBFloat16).to(torch::kFloat32); };
  torch::Tensor ref = torch::matmul(round(x), round(lin->weight).t()) + round(lin->bias) +
                      torch::matmul(torch::matmul(round(x), round(lin->lora_a).t()),
                                    round(lin->lora_b).t()) * lin->scaling();
  torch::Tensor y = lin->forward(x);
  EXPECT_EQ(y.scalar_type(), torch::kFloat32);
  // the bfloat16 kernels round their output (and the adapter's intermediate) to bfloat16
  const double tol = 2e-2 * ref.abs().max().item<double>();
  const double err = MaxAbsDiff(y, ref);
  EXPECT_LE(err, tol) << "worst error " << err;
  lin->compute = torch::kFloat32;
  EXPECT_GT(MaxAbsDiff(lin->forward(x), y), 0.0) << "float32 products must differ from bfloat16";
}

TEST(LoraLinear, BfloatProductsTrainTheFloatWeights) {
  torch::manual_seed(4);
  LoraLinear lin(LoraLinearOptions(16, 8));
  lin->compute = torch::kBFloat16;
  torch::Tensor x = torch::randn({4, 16});
  lin->forward(x).pow(2).sum().backward();
  ASSERT_TRUE(lin->weight.grad().defined());
  EXPECT_EQ(lin->weight.grad().scalar_type(), torch::kFloat32);
  torch::Tensor w = lin->weight.detach().clone().requires_grad_(true);
  torch::nn::functional::linear(x, w, lin->bias.detach()).pow(2).sum().backward();
  const double rel = MaxAbsDiff(lin->weight.grad(), w.grad()) / w.grad().abs().max().item<double>();
  EXPECT_LE(rel, 3e-2) << "bfloat16 gradient vs float32: worst relative error " << rel;
}

// Without grad the bfloat16 weight is cast once and reused (CastCache). The reused copy must
// give what a fresh cast gives, in and out of inference mode, and never outlive a change of the
// weight: an in-place update (an optimizer step), Merge, new tensors, another dtype.
TEST(LoraLinear, CachedBfloatWeightsFollowEveryChange) {
  torch::manual_seed(5);
  LoraLinear lin(LoraLinearOptions(32, 16).rank(2));
  lin->compute = torch::kBFloat16;
  torch::Tensor x = torch::randn({6, 32});
  auto fresh = [&] {  // the uncached path: with grad, every call casts
    torch::Tensor y = lin->forward(x).detach();
    return y;
  };
  auto cached = [&](bool inference) {
    torch::NoGradGuard no_grad;
    c10::optional<c10::InferenceMode> mode;
    if (inference) mode.emplace();
    return lin->forward(x).clone();
  };
  auto expect_same = [&](const char* what) {
    const torch::Tensor ref = fresh();
    for (bool inference : {false, true}) {
      const double err = MaxAbsDiff(cached(inference), ref);
      EXPECT_EQ(err, 0.0) << what << (inference ? " (inference mode)" : "") << ": worst " << err;
    }
  };
  expect_same("first call");
  expect_same("second call, from the cache");
  {
    torch::NoGradGuard g;
    lin->weight.add_(0.5);  // an optimizer's in-place step
  }
  expect_same("after an in-place update of the weight");
  {
    torch::NoGradGuard g;
    lin->bias.mul_(-3.0);
  }
  expect_same("after an in-place update of the bias");
  {
    torch::NoGradGuard g;
    lin->lora_b.normal_();
  }
  lin->Merge();
  expect_same("after Merge");
  lin->weight = torch::randn({16, 32});  // a new tensor (loading replaces it)
  expect_same("after a new weight tensor");
  lin->compute = torch::kFloat32;
  expect_same("after a change of the products' dtype");
  // a clone has its own cache: its changed weight changes its output, not the original's
  LoraLinear other(LoraLinearOptions(32, 16));
  other->compute = torch::kBFloat16;
  torch::NoGradGuard g;
  const torch::Tensor before = other->forward(x).clone();  // fills the original's cache
  LoraLinear copy = std::dynamic_pointer_cast<LoraLinearImpl>(other->clone());
  copy->weight.mul_(2.0);
  EXPECT_GT(MaxAbsDiff(copy->forward(x), before), 1e-2) << "the clone used a stale weight";
  EXPECT_EQ(MaxAbsDiff(other->forward(x), before), 0.0) << "the clone changed the original";
}

// RoPE's tables are kept per thread by sequence length, width, theta and dtype: each must be
// the one its key computes, whatever was made before, and serve training (gradients) too.
TEST(Rope, KeptTablesMatchTheirKey) {
  torch::manual_seed(6);
  for (int round = 0; round < 2; ++round) {
    for (int64_t L : {3, 7, 5}) {
      for (double theta : {100.0, 10000.0}) {
        torch::Tensor x = torch::randn({2, 2, L, 8}, torch::kFloat64);
        torch::Tensor out = ApplyRope(x, theta);
        // the reference: position p, pair (i, i + 4) rotated by p · theta^(-2i/8)
        torch::Tensor ref = torch::empty_like(x);
        for (int64_t p = 0; p < L; ++p)
          for (int64_t i = 0; i < 4; ++i) {
            const double a = double(p) * std::pow(theta, -2.0 * double(i) / 8.0);
            auto x1 = x.select(2, p).select(-1, i), x2 = x.select(2, p).select(-1, i + 4);
            ref.select(2, p).select(-1, i).copy_(x1 * std::cos(a) - x2 * std::sin(a));
            ref.select(2, p).select(-1, i + 4).copy_(x2 * std::cos(a) + x1 * std::sin(a));
          }
        const double err = MaxAbsDiff(out, ref);
        EXPECT_LT(err, 1e-6) << "L " << L << " theta " << theta << " round " << round
                             << ": worst " << err;
      }
    }
  }
  torch::Tensor x = torch::randn({1, 1, 4, 8}, torch::requires_grad());
  {
    const c10::InferenceMode inference;  // tables made here must still serve autograd below
    ApplyRope(torch::randn({1, 1, 9, 8}), 500.0);
  }
  torch::Tensor y = ApplyRope(torch::randn({1, 1, 9, 8}, torch::requires_grad()), 500.0);
  EXPECT_NO_THROW(y.sum().backward());
  ApplyRope(x, 500.0).pow(2).sum().backward();
  // a rotation keeps the norm: d/dx sum((Rx)^2) = 2x
  EXPECT_LT(MaxAbsDiff(x.grad(), 2 * x.detach()), 1e-5);
}

TEST(Conv2dIn, MatchesTheModuleInFloatAndRoundsInBfloat) {
  torch::manual_seed(5);
  torch::nn::Conv2d conv(torch::nn::Conv2dOptions(3, 6, 5).stride(2).padding(2));
  torch::Tensor x = torch::randn({2, 3, 16, 16});
  torch::NoGradGuard no_grad;
  torch::Tensor f32 = conv->forward(x);
  EXPECT_EQ(MaxAbsDiff(Conv2dIn(*conv, x, torch::kFloat32), f32), 0.0);
  torch::Tensor bf = Conv2dIn(*conv, x, torch::kBFloat16);
  EXPECT_EQ(bf.scalar_type(), torch::kFloat32);
  EXPECT_EQ(bf.sizes(), f32.sizes());
  const double rel = MaxAbsDiff(bf, f32) / f32.abs().max().item<double>();
  EXPECT_GT(rel, 0.0);
  EXPECT_LE(rel, 3e-2) << "worst relative error " << rel;
}

TEST(LoraLinear, InitFollowsPeftGaussian) {
  torch::manual_seed(4);
  LoraLinear lin(LoraLinearOptions(256, 64).rank(32).alpha(16));
  EXPECT_EQ(lin->lora_b.abs().max().item<float>(), 0.0f);
  EXPECT_NEAR(lin->lora_a.std().item<double>(), 1.0 / 32, 0.003);
  EXPECT_DOUBLE_EQ(lin->scaling(), 0.5);
}

TEST(Block, FiniteDifferenceGradient) {
  torch::manual_seed(5);
  BlockOptions o;
  o.width = 8;
  o.heads = 2;
  o.mlp_hidden = 12;
  o.lora_rank = 2;
  Block blk(o);
  blk->to(torch::kFloat64);
  torch::Tensor x = torch::randn({1, 3, 8}, torch::kFloat64).requires_grad_(true);
  auto loss_of = [&](const torch::Tensor& in) { return blk->forward(in, torch::Tensor()).pow(2).sum(); };
  loss_of(x).backward();
  torch::Tensor grad = x.grad().clone();
  const double eps = 1e-6;
  double worst = 0;
  for (int64_t i = 0; i < x.numel(); ++i) {
    torch::Tensor xp = x.detach().clone(), xm = x.detach().clone();
    xp.view({-1})[i] += eps;
    xm.view({-1})[i] -= eps;
    const double fd = (loss_of(xp).item<double>() - loss_of(xm).item<double>()) / (2 * eps);
    worst = std::max(worst, std::fabs(fd - grad.view({-1})[i].item<double>()) / (1.0 + std::fabs(fd)));
  }
  EXPECT_LT(worst, 1e-6) << "worst relative finite-difference error " << worst;
}

}  // namespace
}  // namespace muvla::model
