#include "diag/attention.h"

#include "core/error.h"

namespace muvla::diag {

const char* TokenGroupName(int group) {
  static const char* kNames[kNumGroups] = {"BOS", "VIS", "KP", "PROPRIO", "MEM", "TEXT", "ACTION",
                                           "PAD"};
  MUVLA_CHECK(group >= 0 && group < kNumGroups, "TokenGroupName: group {} out of range", group);
  return kNames[group];
}

std::vector<int> TokenGroups(const model::ModelConfig& c, int64_t text_len, int64_t length) {
  const int64_t vis = int64_t(c.num_images()) * c.patches_per_image();
  const int64_t used = c.prefix_tokens() + c.memory_tokens + text_len + c.action_tokens() + 1;
  MUVLA_CHECK(text_len >= 1 && used <= length,
              "TokenGroups: {} prompt tokens need {} positions, the sequence has {}", text_len,
              used, length);
  std::vector<int> g;
  g.reserve(size_t(length));
  auto add = [&](int64_t n, int group) { g.insert(g.end(), size_t(n), group); };
  add(1, kBos);
  add(vis, kVis);
  add(c.keypoint_tokens(), kKeypoint);
  add(1, kProprio);
  add(c.memory_tokens, kMemory);
  add(text_len, kText);
  add(c.action_tokens() + 1, kAction);  // the placeholders and STOP
  add(length - used, kPad);
  return g;
}

torch::Tensor AttentionRollout(const std::vector<torch::Tensor>& layers) {
  MUVLA_CHECK(!layers.empty(), "AttentionRollout: no layers");
  torch::Tensor r;
  for (const torch::Tensor& a : layers) {
    MUVLA_CHECK(a.dim() == 3 && a.size(1) == a.size(2),
                "AttentionRollout: a layer's attention must be (h, L, L), got {}",
                c10::str(a.sizes()));
    torch::Tensor mean = a.to(torch::kFloat64).mean(0);
    torch::Tensor hat = 0.5 * mean + 0.5 * torch::eye(mean.size(0), mean.options());
    hat = hat / hat.sum(-1, true);
    r = r.defined() ? hat.mm(r) : hat;
  }
  return r;
}

namespace {

// The action rows of `m` (L, L), each row's mass per group, averaged over the rows.
std::array<double, kNumGroups> RowShares(const torch::Tensor& m, const std::vector<int>& groups) {
  const int64_t L = m.size(0);
  MUVLA_CHECK(int64_t(groups.size()) == L, "attention shares: {} groups for {} positions",
              groups.size(), L);
  torch::Tensor onehot = torch::zeros({L, kNumGroups}, torch::kFloat64);
  std::vector<int64_t> rows;
  for (int64_t i = 0; i < L; ++i) {
    onehot[i][groups[size_t(i)]] = 1.0;
    if (groups[size_t(i)] == kAction) rows.push_back(i);
  }
  MUVLA_CHECK(!rows.empty(), "attention shares: the sequence has no action rows");
  torch::Tensor sel = m.to(torch::kFloat64).index_select(0, torch::tensor(rows, torch::kLong));
  torch::Tensor per = sel.mm(onehot).mean(0);
  std::array<double, kNumGroups> out{};
  for (int g = 0; g < kNumGroups; ++g) out[size_t(g)] = per[g].item<double>();
  return out;
}

}  // namespace

AttentionShares ActionAttentionShares(const std::vector<torch::Tensor>& layers,
                                      const std::vector<int>& groups) {
  AttentionShares s;
  for (const torch::Tensor& a : layers) s.raw.push_back(RowShares(a.to(torch::kFloat64).mean(0), groups));
  s.rollout = RowShares(AttentionRollout(layers), groups);
  return s;
}

}  // namespace muvla::diag
