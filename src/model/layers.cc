#include "model/layers.h"

#include <cmath>
#include <limits>
#include <tuple>
#include <utility>
#include <vector>

#include "core/error.h"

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
  cast_cache_ = std::make_shared<CastCache>();
}

torch::ScalarType ComputeDtype(const std::string& name) {
  if (name == "float32") return torch::kFloat32;
  if (name == "bfloat16") return torch::kBFloat16;
  MUVLA_FAIL("compute dtype must be float32 or bfloat16, got '{}'", name);
}

namespace {
// float32 compute means "no rounding": the product runs in the inputs' dtype (float64 in tests)
bool Rounds(torch::ScalarType in, torch::ScalarType compute) {
  return compute != torch::kFloat32 && in != compute;
}
}  // namespace

torch::Tensor MatmulIn(const torch::Tensor& a, const torch::Tensor& b, torch::ScalarType compute) {
  if (!Rounds(a.scalar_type(), compute)) return torch::matmul(a, b);
  return torch::matmul(a.to(compute), b.to(compute)).to(a.scalar_type());
}

torch::Tensor Conv2dIn(torch::nn::Conv2dImpl& conv, const torch::Tensor& x,
                       torch::ScalarType compute) {
  if (!Rounds(x.scalar_type(), compute)) return conv.forward(x);
  const auto& o = conv.options;  // zero padding (the model's convolutions all pad with zeros)
  namespace F = torch::nn::functional;
  auto fo = F::Conv2dFuncOptions().stride(o.stride()).padding(o.padding()).dilation(o.dilation())
                .groups(o.groups());
  if (conv.bias.defined()) fo = fo.bias(conv.bias.to(compute));
  return F::conv2d(x.to(compute), conv.weight.to(compute), fo).to(x.scalar_type());
}

torch::Tensor LoraLinearImpl::forward(const torch::Tensor& x) {
  const torch::ScalarType in = x.scalar_type();
  const bool cast = Rounds(in, compute);
  const torch::Tensor xc = cast ? x.to(compute) : x;
  torch::Tensor w = weight, b = bias;
  if (cast && !torch::GradMode::is_enabled()) {
    std::tie(w, b) = cast_cache_->Get(weight, bias, compute);
  } else if (cast) {
    w = weight.to(compute);
    if (bias.defined()) b = bias.to(compute);
  }
  torch::Tensor y = torch::nn::functional::linear(xc, w, b);
  if (options.rank() > 0 && !merged_) {
    const torch::Tensor a = cast ? lora_a.to(compute) : lora_a;
    const torch::Tensor bb = cast ? lora_b.to(compute) : lora_b;
    y = y + torch::matmul(torch::matmul(xc, a.t()), bb.t()) * scaling();
  }
  return cast ? y.to(in) : y;
}

std::pair<torch::Tensor, torch::Tensor> CastCache::Get(const torch::Tensor& weight,
                                                        const torch::Tensor& bias,
                                                        torch::ScalarType dtype) {
  const std::lock_guard<std::mutex> lock(mutex_);
  const auto same = [](const Source& s, const torch::Tensor& t) {
    return s.tensor.defined() == t.defined() &&
           (!t.defined() ||
            (s.tensor.unsafeGetTensorImpl() == t.unsafeGetTensorImpl() && s.version == t._version()));
  };
  if (dtype_ != dtype || !same(weight_, weight) || !same(bias_, bias)) {
    const c10::InferenceMode normal_tensors(false);
    const torch::NoGradGuard no_grad;
    weight_ = {weight, weight._version()};
    bias_ = {bias, bias.defined() ? bias._version() : 0};
    dtype_ = dtype;
    cast_weight_ = weight.to(dtype);
    cast_bias_ = bias.defined() ? bias.to(dtype) : torch::Tensor();
  }
  return {cast_weight_, cast_bias_};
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

namespace {

// The (L, dh) cos and sin tables of ApplyRope, in the dtype and on the device of x. They depend
// only on their key, so each thread keeps the ones it made (a forward recomputed them for every
// q and k of every block: ~12 ops each). Made outside inference mode and without grad, they
// serve training and inference alike.
std::pair<torch::Tensor, torch::Tensor> RopeTables(int64_t L, int64_t dh, double theta,
                                                   torch::ScalarType dtype, torch::Device device) {
  struct Entry {
    int64_t L, dh;
    double theta;
    torch::ScalarType dtype;
    torch::Device device;
    torch::Tensor cos, sin;
  };
  thread_local std::vector<Entry> cache;
  for (const Entry& e : cache)
    if (e.L == L && e.dh == dh && e.theta == theta && e.dtype == dtype && e.device == device)
      return {e.cos, e.sin};
  const c10::InferenceMode normal_tensors(false);
  const torch::NoGradGuard no_grad;
  const int64_t half = dh / 2;
  auto opts = torch::TensorOptions().dtype(torch::kFloat32).device(device);
  torch::Tensor inv = torch::pow(theta, -torch::arange(0, half, opts) * 2.0 / double(dh));  // (half)
  torch::Tensor ang = torch::outer(torch::arange(0, L, opts), inv);                       // (L, half)
  torch::Tensor cos = torch::cat({ang.cos(), ang.cos()}, -1).to(dtype);                    // (L, dh)
  torch::Tensor sin = torch::cat({ang.sin(), ang.sin()}, -1).to(dtype);
  if (cache.size() >= 32) cache.clear();  // sequence lengths vary with the prompts: a bound
  cache.push_back({L, dh, theta, dtype, device, cos, sin});
  return {cos, sin};
}

}  // namespace

torch::Tensor ApplyRope(const torch::Tensor& x, double theta) {
  const int64_t L = x.size(2), dh = x.size(3), half = dh / 2;
  const auto [cos, sin] = RopeTables(L, dh, theta, x.scalar_type(), x.device());
  torch::Tensor x1 = x.slice(-1, 0, half), x2 = x.slice(-1, half, dh);
  torch::Tensor rotated = torch::cat({-x2, x1}, -1);
  return x * cos + rotated * sin;
}

torch::Tensor Attention(const torch::Tensor& q, const torch::Tensor& k, const torch::Tensor& v,
                        const torch::Tensor& mask, torch::ScalarType compute, torch::Tensor* probs) {
  torch::Tensor scores = MatmulIn(q, k.transpose(-2, -1), compute) / std::sqrt(double(q.size(-1)));
  if (mask.defined()) scores = scores + mask;
  torch::Tensor p = torch::softmax(scores, -1);
  if (probs) *probs = p.detach();
  return MatmulIn(p, v, compute);
}

BlockImpl::BlockImpl(const BlockOptions& o) : options_(o) {
  auto lin = [&](const char* name, int64_t in, int64_t out, bool bias) {
    LoraLinear l = register_module(
        name, LoraLinear(LoraLinearOptions(in, out).bias(bias).rank(o.lora_rank).alpha(o.lora_alpha)));
    l->compute = o.compute;
    return l;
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

void BlockImpl::set_compute(torch::ScalarType compute) {
  options_.compute = compute;
  for (const auto& child : modules(/*include_self=*/false))
    if (auto* lora = dynamic_cast<LoraLinearImpl*>(child.get())) lora->compute = compute;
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
  torch::Tensor att =
      Attention(q, k, v, mask, options_.compute, keep_attention ? &last_attention : nullptr);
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
