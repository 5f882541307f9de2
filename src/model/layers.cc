#include "model/layers.h"

#include <cmath>
#include <limits>

namespace muvla::model {

LoraLinearImpl::LoraLinearImpl(const LoraLinearOptions& options_) : options(options_) { reset(); }

void LoraLinearImpl::reset() {
  const int64_t in = options.in_features(), out = options.out_features(), r = options.rank();
  // PyTorch's Linear init: kaiming-uniform(a = sqrt(5)) -> U(-1/sqrt(in), 1/sqrt(in))
  const double bound = 1.0 / std::sqrt(double(in));
  weight = register_parameter("weight", torch::empty({out, in}).uniform_(-bound, bound));
  if (options.bias()) bias = register_parameter("bias", torch::empty({out}).uniform_(-bound, bound));
  if (r > 0) {
    lora_a = register_parameter("lora_a", torch::randn({r, in}) * (1.0 / double(r)));
    lora_b = register_parameter("lora_b", torch::zeros({out, r}));
  }
  merged_ = false;
}

torch::Tensor LoraLinearImpl::forward(const torch::Tensor& x) {
  torch::Tensor y = torch::nn::functional::linear(x, weight, bias.defined() ? bias : torch::Tensor());
  if (options.rank() > 0 && !merged_) {
    y = y + torch::matmul(torch::matmul(x, lora_a.t()), lora_b.t()) * scaling();
  }
  return y;
}

void LoraLinearImpl::Merge() {
  if (options.rank() == 0 || merged_) return;
  torch::NoGradGuard no_grad;
  weight.add_(torch::matmul(lora_b, lora_a) * scaling());
  merged_ = true;
}

torch::Tensor RmsNormImpl::forward(const torch::Tensor& x) {
  // reduced-precision inputs are normalised in float32; float32/float64 stay as they are
  const bool low = x.scalar_type() == torch::kBFloat16 || x.scalar_type() == torch::kHalf;
  torch::Tensor xf = low ? x.to(torch::kFloat32) : x;
  torch::Tensor y = xf * torch::rsqrt(xf.pow(2).mean(-1, /*keepdim=*/true) + eps_);
  return y.to(x.scalar_type()) * weight;
}

torch::Tensor CellCentres(int64_t n, const torch::TensorOptions& options) {
  return (torch::arange(n, options) + 0.5) / double(n) * 2.0 - 1.0;
}

torch::Tensor ApplyRope(const torch::Tensor& x, double theta) {
  const int64_t L = x.size(2), dh = x.size(3), half = dh / 2;
  auto opts = torch::TensorOptions().dtype(torch::kFloat32).device(x.device());
  torch::Tensor inv = torch::pow(theta, -torch::arange(0, half, opts) * 2.0 / double(dh));  // (half)
  torch::Tensor ang = torch::outer(torch::arange(0, L, opts), inv);                       // (L, half)
  torch::Tensor cos = torch::cat({ang.cos(), ang.cos()}, -1).to(x.scalar_type());          // (L, dh)
  torch::Tensor sin = torch::cat({ang.sin(), ang.sin()}, -1).to(x.scalar_type());
  torch::Tensor x1 = x.slice(-1, 0, half), x2 = x.slice(-1, half, dh);
  torch::Tensor rotated = torch::cat({-x2, x1}, -1);
  return x * cos + rotated * sin;
}

torch::Tensor Attention(const torch::Tensor& q, const torch::Tensor& k, const torch::Tensor& v,
                        const torch::Tensor& mask) {
  torch::Tensor scores = torch::matmul(q, k.transpose(-2, -1)) / std::sqrt(double(q.size(-1)));
  if (mask.defined()) scores = scores + mask;
  return torch::matmul(torch::softmax(scores, -1), v);
}

BlockImpl::BlockImpl(const BlockOptions& o) : options_(o) {
  auto lin = [&](const char* name, int64_t in, int64_t out, bool bias) {
    return register_module(
        name, LoraLinear(LoraLinearOptions(in, out).bias(bias).rank(o.lora_rank).alpha(o.lora_alpha)));
  };
  const bool bias = !o.llama;  // Llama linears have no bias; ViT linears do
  if (o.llama) {
    rms1_ = register_module("norm1", RmsNorm(o.width, o.norm_eps));
    rms2_ = register_module("norm2", RmsNorm(o.width, o.norm_eps));
  } else {
    ln1_ = register_module("norm1", torch::nn::LayerNorm(torch::nn::LayerNormOptions({o.width}).eps(o.norm_eps)));
    ln2_ = register_module("norm2", torch::nn::LayerNorm(torch::nn::LayerNormOptions({o.width}).eps(o.norm_eps)));
  }
  q_ = lin("q", o.width, o.width, bias);
  k_ = lin("k", o.width, o.width, bias);
  v_ = lin("v", o.width, o.width, bias);
  o_ = lin("o", o.width, o.width, bias);
  if (o.llama) gate_ = lin("gate", o.width, o.mlp_hidden, false);
  up_ = lin("up", o.width, o.mlp_hidden, bias);
  down_ = lin("down", o.mlp_hidden, o.width, bias);
}

torch::Tensor BlockImpl::Norm1(const torch::Tensor& x) { return options_.llama ? rms1_(x) : ln1_(x); }
torch::Tensor BlockImpl::Norm2(const torch::Tensor& x) { return options_.llama ? rms2_(x) : ln2_(x); }

torch::Tensor BlockImpl::forward(const torch::Tensor& x, const torch::Tensor& mask) {
  const int64_t B = x.size(0), L = x.size(1), C = x.size(2), h = options_.heads, dh = C / h;
  torch::Tensor n = Norm1(x);
  auto heads = [&](const torch::Tensor& t) { return t.view({B, L, h, dh}).transpose(1, 2); };
  torch::Tensor q = heads(q_(n)), k = heads(k_(n)), v = heads(v_(n));
  if (options_.llama) {
    q = ApplyRope(q, options_.rope_theta);
    k = ApplyRope(k, options_.rope_theta);
  }
  torch::Tensor att;
  if (keep_attention) {
    torch::Tensor scores = torch::matmul(q, k.transpose(-2, -1)) / std::sqrt(double(dh));
    if (mask.defined()) scores = scores + mask;
    torch::Tensor p = torch::softmax(scores, -1);
    last_attention = p.detach();
    att = torch::matmul(p, v);
  } else {
    att = Attention(q, k, v, mask);
  }
  torch::Tensor y = x + o_(att.transpose(1, 2).reshape({B, L, C}));
  torch::Tensor n2 = Norm2(y);
  torch::Tensor hidden = options_.llama ? torch::silu(gate_(n2)) * up_(n2) : torch::gelu(up_(n2));
  return y + down_(hidden);
}

void ForEachLora(torch::nn::Module& module, const std::function<void(LoraLinearImpl&)>& fn) {
  for (const auto& child : module.modules(/*include_self=*/true)) {
    if (auto* lora = dynamic_cast<LoraLinearImpl*>(child.get())) fn(*lora);
  }
}

}  // namespace muvla::model
