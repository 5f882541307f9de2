// Building blocks of the VLA (libtorch). Shapes: B batch, L sequence, C width, h heads,
// dh = C / h head width. Attention is plain matmul + softmax with an additive mask, so the
// same code builds against libtorch 1.13 (no public SDPA) and 2.x.
#pragma once

#include <cstdint>
#include <memory>
#include <mutex>
#include <utility>

#include <torch/torch.h>

namespace muvla::model {

// ---------------------------------------------------------------------------------------------
// Mixed precision (ModelConfig::compute): with compute = bfloat16, a product of inputs of another
// dtype (float32 parameters and activations) rounds both operands to bfloat16, multiplies there
// (oneDNN's AVX-512 BF16 kernels on this CPU), and returns the result in the input's dtype.
// compute = float32 rounds nothing: the product runs in its inputs' dtype (float64 in tests). Everything between products (norms, softmax,
// residuals, the optimizer's master weights) stays in the input's dtype.
// a · b (torch::matmul) computed in `compute`
torch::Tensor MatmulIn(const torch::Tensor& a, const torch::Tensor& b, torch::ScalarType compute);
// a zero-padded Conv2d module's forward, computed in `compute`
torch::Tensor Conv2dIn(torch::nn::Conv2dImpl& conv, const torch::Tensor& x,
                       torch::ScalarType compute);
// "float32" | "bfloat16" -> the dtype (throws naming the value)
torch::ScalarType ComputeDtype(const std::string& name);

// LoraLinear: y = x Wᵀ + b + (alpha / r) · (x Aᵀ) Bᵀ, A ~ N(0, (1/r)²), B = 0 (PEFT "gaussian").
// With rank 0 it is a plain Linear. Merge() folds the adapter into W (for inference); merged
// and unmerged forwards agree to float rounding. `compute` as above.
struct LoraLinearOptions {
  LoraLinearOptions(int64_t in, int64_t out) : in_features_(in), out_features_(out) {}
  TORCH_ARG(int64_t, in_features);
  TORCH_ARG(int64_t, out_features);
  TORCH_ARG(bool, bias) = true;
  TORCH_ARG(int64_t, rank) = 0;
  TORCH_ARG(double, alpha) = 16.0;
};

// A weight and bias in a product dtype, cast once and reused while neither changes (no grad:
// inference). An in-place update (an optimizer step, Merge, loading) bumps the tensor's version
// and a new tensor has another identity, so a stale copy is never returned. Thread-safe; the
// copies are normal tensors (made outside inference mode), usable in and out of it.
class CastCache {
 public:
  std::pair<torch::Tensor, torch::Tensor> Get(const torch::Tensor& weight,
                                              const torch::Tensor& bias, torch::ScalarType dtype);

 private:
  struct Source {
    torch::Tensor tensor;  // held: its identity cannot be reused while it is the key
    int64_t version = 0;
  };
  std::mutex mutex_;
  Source weight_, bias_;
  torch::ScalarType dtype_ = torch::kFloat32;
  torch::Tensor cast_weight_, cast_bias_;
};

class LoraLinearImpl : public torch::nn::Cloneable<LoraLinearImpl> {
 public:
  explicit LoraLinearImpl(const LoraLinearOptions& options);
  void reset() override;
  torch::Tensor forward(const torch::Tensor& x);  // (..., in) -> (..., out)
  void Merge();
  bool merged() const { return merged_; }
  double scaling() const { return options.rank() > 0 ? options.alpha() / options.rank() : 0.0; }

  LoraLinearOptions options;
  torch::Tensor weight;  // (out, in)
  torch::Tensor bias;    // (out) or undefined
  torch::Tensor lora_a;  // (r, in) or undefined
  torch::Tensor lora_b;  // (out, r) or undefined
  torch::ScalarType compute = torch::kFloat32;

 private:
  bool merged_ = false;
  // forward's product-dtype weight and bias without grad; made anew by reset (a clone's too)
  std::shared_ptr<CastCache> cast_cache_;
};
TORCH_MODULE(LoraLinear);

// ---------------------------------------------------------------------------------------------
// RMSNorm: x / sqrt(mean(x²) + eps) · w (Llama).
class RmsNormImpl : public torch::nn::Cloneable<RmsNormImpl> {
 public:
  RmsNormImpl(int64_t width, double eps) : width_(width), eps_(eps) { reset(); }
  void reset() override { weight = register_parameter("weight", torch::ones({width_})); }
  torch::Tensor forward(const torch::Tensor& x);
  torch::Tensor weight;

 private:
  int64_t width_;
  double eps_;
};
TORCH_MODULE(RmsNorm);

// The centres of n equal cells spanning [-1, 1]: cell i at (i + 0.5) / n · 2 − 1. The image
// coordinate convention of the keypoint soft-argmax, the object head's patch grid and the
// heatmap loss's targets.
torch::Tensor CellCentres(int64_t n, const torch::TensorOptions& options);

// RoPE (Llama "rotate half" convention) on x (B, h, L, dh) at positions 0..L-1:
// out[..., i] = x_i cos θ_{p,i} − x_{i+dh/2} sin θ_{p,i}, out[..., i+dh/2] = x_{i+dh/2} cos + x_i sin,
// θ_{p,i} = p · theta^(−2i/dh).
torch::Tensor ApplyRope(const torch::Tensor& x, double theta);

// softmax(q kᵀ / sqrt(dh) + mask) v. q, k, v: (B, h, L, dh); mask additive, broadcastable to
// (B, h, L, L) (0 = attend, −inf = blocked), or undefined for none. The two products compute
// in `compute`, the scores and the softmax in q's dtype. With `probs`, the attention
// probabilities (B, h, L, L) are kept there (detached).
torch::Tensor Attention(const torch::Tensor& q, const torch::Tensor& k, const torch::Tensor& v,
                        const torch::Tensor& mask, torch::ScalarType compute = torch::kFloat32,
                        torch::Tensor* probs = nullptr);

// ---------------------------------------------------------------------------------------------
// Pre-norm transformer block: x + Attn(Norm(x)), then x + Mlp(Norm(x)).
// llama = true: RMSNorm, RoPE, SwiGLU (backbone). llama = false: LayerNorm, no RoPE, GELU MLP
// (the ViT). Every linear is a LoraLinear of the given rank.
struct BlockOptions {
  int64_t width = 128, heads = 4, mlp_hidden = 344, lora_rank = 0;
  double lora_alpha = 16.0, norm_eps = 1e-5, rope_theta = 10000.0;
  bool llama = true;
  torch::ScalarType compute = torch::kFloat32;  // of every linear and the attention products
};

class BlockImpl : public torch::nn::Module {
 public:
  explicit BlockImpl(const BlockOptions& options);
  // x (B, L, C), mask additive (B, 1, L, L) or undefined -> (B, L, C)
  torch::Tensor forward(const torch::Tensor& x, const torch::Tensor& mask);
  // When set, the attention probabilities (B, h, L, L) of the last forward are kept here.
  bool keep_attention = false;
  torch::Tensor last_attention;
  // BlockOptions::compute, for the attention products and every linear of the block
  void set_compute(torch::ScalarType compute);

 private:
  torch::Tensor Norm1(const torch::Tensor& x);
  torch::Tensor Norm2(const torch::Tensor& x);
  BlockOptions options_;
  RmsNorm rms1_{nullptr}, rms2_{nullptr};
  torch::nn::LayerNorm ln1_{nullptr}, ln2_{nullptr};
  LoraLinear q_{nullptr}, k_{nullptr}, v_{nullptr}, o_{nullptr};
  LoraLinear gate_{nullptr}, up_{nullptr}, down_{nullptr};
};
TORCH_MODULE(Block);

// Visits every LoraLinear inside `module` (recursively).
void ForEachLora(torch::nn::Module& module, const std::function<void(LoraLinearImpl&)>& fn);

}  // namespace muvla::model
