#include "model/inputs.h"

#include <cstring>

#include "core/error.h"

namespace muvla::model {

TextTensors EncodeTexts(const Tokenizer& tokenizer, const std::vector<std::string>& instructions,
                        int max_tokens) {
  const int64_t B = int64_t(instructions.size());
  std::vector<std::vector<int64_t>> ids(B);
  int64_t T = 1;
  for (int64_t b = 0; b < B; ++b) {
    ids[b] = tokenizer.EncodePrompt(instructions[b], max_tokens);
    MUVLA_CHECK(!ids[b].empty(), "EncodeTexts: instruction {} encodes to no tokens", b);
    T = std::max<int64_t>(T, int64_t(ids[b].size()));
  }
  TextTensors out;
  out.ids = torch::full({B, T}, Tokenizer::kPad, torch::kLong);
  out.len = torch::empty({B}, torch::kLong);
  auto acc = out.ids.accessor<int64_t, 2>();
  for (int64_t b = 0; b < B; ++b) {
    for (size_t t = 0; t < ids[b].size(); ++t) acc[b][int64_t(t)] = ids[b][t];
    out.len[b] = int64_t(ids[b].size());
  }
  return out;
}

torch::Tensor TensorFromBuffer(const std::vector<float>& buffer, std::vector<int64_t> shape) {
  torch::Tensor t = torch::empty(shape, torch::kFloat32);
  MUVLA_CHECK(size_t(t.numel()) == buffer.size(), "TensorFromBuffer: {} values for {} elements",
              buffer.size(), t.numel());
  if (!buffer.empty()) std::memcpy(t.data_ptr<float>(), buffer.data(), buffer.size() * sizeof(float));
  return t;
}

std::string Shape(const torch::Tensor& t) {
  if (!t.defined()) return "undefined";
  std::string s = "(";
  for (int64_t i = 0; i < t.dim(); ++i) s += (i ? ", " : "") + std::to_string(t.size(i));
  return s + ")";
}

}  // namespace muvla::model
