// Tensors <-> safetensors files: a module's parameters and buffers by their dotted names.
#pragma once

#include <map>
#include <string>
#include <vector>

#include <torch/torch.h>

#include "core/safetensors.h"

namespace muvla::model {

core::TensorData ToTensorData(const torch::Tensor& t);       // contiguous CPU copy
torch::Tensor FromTensorData(const core::TensorData& data);  // CPU tensor (owns its memory)

// Every parameter and buffer of `module`, by name.
std::map<std::string, torch::Tensor> NamedState(torch::nn::Module& module);

void SaveModule(torch::nn::Module& module, const std::string& path,
                const std::map<std::string, std::string>& metadata = {});

// "(2, 3)": a shape as the load errors print it.
std::string ShapeStr(const std::vector<int64_t>& shape);

struct LoadOptions {
  bool allow_missing_lora = false;  // --init from a base checkpoint into a LoRA model
  // Tensors the condition adds to its base (--init of a memory model from a memoryless or
  // other-m base: "memory_init"): absent from the file or shaped differently there, they keep
  // the module's fresh initialisation. Present with the model's shape, they load as usual
  // (dtype checked).
  std::vector<std::string> fresh_if_mismatched;
};
// Copies every tensor of the file into the module. A missing or unexpected tensor, or a shape
// or dtype that differs, throws Error naming the tensor, the file, and both values. Returns the
// tensors left at their fresh initialisation (options.fresh_if_mismatched), each described as
// "name (file shape (..) / absent, model shape (..))".
std::vector<std::string> LoadModule(torch::nn::Module& module, const std::string& path,
                                    const LoadOptions& options = {});
std::vector<std::string> LoadModule(torch::nn::Module& module, const core::SafetensorsFile& file,
                                    const std::string& source, const LoadOptions& options = {});

}  // namespace muvla::model
