// Tensors <-> safetensors files: a module's parameters and buffers by their dotted names.
#pragma once

#include <map>
#include <string>

#include <torch/torch.h>

#include "core/safetensors.h"

namespace muvla::model {

core::TensorData ToTensorData(const torch::Tensor& t);       // contiguous CPU copy
torch::Tensor FromTensorData(const core::TensorData& data);  // CPU tensor (owns its memory)

// Every parameter and buffer of `module`, by name.
std::map<std::string, torch::Tensor> NamedState(torch::nn::Module& module);

void SaveModule(torch::nn::Module& module, const std::string& path,
                const std::map<std::string, std::string>& metadata = {});

struct LoadOptions {
  bool allow_missing_lora = false;  // --init from a base checkpoint into a LoRA model
};
// Copies every tensor of the file into the module. A missing or unexpected tensor, or a shape
// or dtype that differs, throws Error naming the tensor, the file, and both values.
void LoadModule(torch::nn::Module& module, const std::string& path, const LoadOptions& options = {});
void LoadModule(torch::nn::Module& module, const core::SafetensorsFile& file,
                const std::string& source, const LoadOptions& options = {});

}  // namespace muvla::model
