// Conversions from plain buffers (loaders, observations) to the Vla's input tensors.
#pragma once

#include <string>
#include <vector>

#include <torch/torch.h>

#include "model/tokenizer.h"

namespace muvla::model {

struct TextTensors {
  torch::Tensor ids;  // (B, T) int64, right-padded with Tokenizer::kPad
  torch::Tensor len;  // (B) int64
};

// Tokenises B instructions (prompt template applied) into padded id tensors.
TextTensors EncodeTexts(const Tokenizer& tokenizer, const std::vector<std::string>& instructions,
                        int max_tokens);

// Copies a float buffer into a new tensor of the given shape (CPU, float32).
torch::Tensor TensorFromBuffer(const std::vector<float>& buffer, std::vector<int64_t> shape);

// "(2, 3)" for error messages; "undefined" for an undefined tensor.
std::string Shape(const torch::Tensor& t);

}  // namespace muvla::model
