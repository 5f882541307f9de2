// Write rules: how the memory read-out of step t becomes the memory input of step t+1, and
// when the recurrent graph is cut. TBPTT(K) and EMA(α) are configurations of one loop
// (trainer.cc), not copies of it.
//   TBPTT(K): M_{t+1} = M'_t (in the graph); backward once per K batches of Σ loss / K; the
//             memory is detached at the window boundary. K = 1 has no cross-step gradient
//             into earlier forwards.
//   EMA(α):   M_{t+1} = α · M'_t.detach() + (1 − α) · M_t.detach(); backward every batch.
#pragma once

#include <memory>
#include <string>

#include <torch/torch.h>

namespace muvla::train {

class WriteRule {
 public:
  virtual ~WriteRule() = default;
  virtual std::string name() const = 0;
  virtual int window() const = 0;  // batches per backward
  // read_out (B, m, D) = M'_t, previous (B, m, D) = M_t (after the reset) -> M_{t+1}
  virtual torch::Tensor Next(const torch::Tensor& read_out, const torch::Tensor& previous) const = 0;
};

class TbpttRule final : public WriteRule {
 public:
  explicit TbpttRule(int k) : k_(k) {}
  std::string name() const override { return "tbptt(K=" + std::to_string(k_) + ")"; }
  int window() const override { return k_; }
  torch::Tensor Next(const torch::Tensor& read_out, const torch::Tensor&) const override {
    return read_out;
  }

 private:
  int k_;
};

class EmaRule final : public WriteRule {
 public:
  explicit EmaRule(double alpha) : alpha_(alpha) {}
  std::string name() const override { return "ema(alpha=" + std::to_string(alpha_) + ")"; }
  int window() const override { return 1; }
  torch::Tensor Next(const torch::Tensor& read_out, const torch::Tensor& previous) const override {
    return alpha_ * read_out.detach() + (1.0 - alpha_) * previous.detach();
  }
  double alpha() const { return alpha_; }

 private:
  double alpha_;
};

std::unique_ptr<WriteRule> MakeWriteRule(const std::string& name, int k, double alpha);

}  // namespace muvla::train
