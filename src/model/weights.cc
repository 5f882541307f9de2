#include "model/weights.h"

#include <algorithm>
#include <cstring>

#include "core/error.h"

namespace muvla::model {

namespace {

core::DType ToDType(torch::ScalarType t) {
  switch (t) {
    case torch::kFloat32: return core::DType::kF32;
    case torch::kFloat64: return core::DType::kF64;
    case torch::kBFloat16: return core::DType::kBF16;
    case torch::kFloat16: return core::DType::kF16;
    case torch::kInt64: return core::DType::kI64;
    case torch::kInt32: return core::DType::kI32;
    case torch::kInt16: return core::DType::kI16;
    case torch::kInt8: return core::DType::kI8;
    case torch::kUInt8: return core::DType::kU8;
    case torch::kBool: return core::DType::kBool;
    default: MUVLA_FAIL("safetensors: unsupported torch dtype {}", c10::toString(t));
  }
}

torch::ScalarType ToScalar(core::DType d) {
  switch (d) {
    case core::DType::kF32: return torch::kFloat32;
    case core::DType::kF64: return torch::kFloat64;
    case core::DType::kBF16: return torch::kBFloat16;
    case core::DType::kF16: return torch::kFloat16;
    case core::DType::kI64: return torch::kInt64;
    case core::DType::kI32: return torch::kInt32;
    case core::DType::kI16: return torch::kInt16;
    case core::DType::kI8: return torch::kInt8;
    case core::DType::kU8: return torch::kUInt8;
    case core::DType::kBool: return torch::kBool;
    default: MUVLA_FAIL("safetensors: dtype {} has no torch equivalent here", core::DTypeName(d));
  }
}

}  // namespace

std::string ShapeStr(const std::vector<int64_t>& s) {
  std::string out = "(";
  for (size_t i = 0; i < s.size(); ++i) out += (i ? ", " : "") + std::to_string(s[i]);
  return out + ")";
}

core::TensorData ToTensorData(const torch::Tensor& t) {
  torch::Tensor c = t.detach().to(torch::kCPU).contiguous();
  core::TensorData d;
  d.dtype = ToDType(c.scalar_type());
  d.shape = c.sizes().vec();
  d.bytes.resize(size_t(c.numel()) * c.element_size());
  if (!d.bytes.empty()) std::memcpy(d.bytes.data(), c.data_ptr(), d.bytes.size());
  return d;
}

torch::Tensor FromTensorData(const core::TensorData& d) {
  torch::Tensor t = torch::empty(d.shape, torch::TensorOptions().dtype(ToScalar(d.dtype)));
  MUVLA_CHECK(size_t(t.numel()) * t.element_size() == d.bytes.size(),
              "safetensors: byte size {} does not match shape {}", d.bytes.size(), ShapeStr(d.shape));
  if (!d.bytes.empty()) std::memcpy(t.data_ptr(), d.bytes.data(), d.bytes.size());
  return t;
}

std::map<std::string, torch::Tensor> NamedState(torch::nn::Module& module) {
  std::map<std::string, torch::Tensor> out;
  for (const auto& p : module.named_parameters(/*recurse=*/true)) out[p.key()] = p.value();
  for (const auto& b : module.named_buffers(/*recurse=*/true)) out[b.key()] = b.value();
  return out;
}

void SaveModule(torch::nn::Module& module, const std::string& path,
                const std::map<std::string, std::string>& metadata) {
  core::SafetensorsFile file;
  for (const auto& [name, t] : NamedState(module)) file.tensors[name] = ToTensorData(t);
  file.metadata = metadata;
  core::WriteSafetensors(path, file);
}

std::vector<std::string> LoadModule(torch::nn::Module& module, const std::string& path,
                                    const LoadOptions& options) {
  return LoadModule(module, core::ReadSafetensors(path), path, options);
}

std::vector<std::string> LoadModule(torch::nn::Module& module, const core::SafetensorsFile& file,
                                    const std::string& source, const LoadOptions& options) {
  std::map<std::string, torch::Tensor> state = NamedState(module);
  for (const auto& [name, data] : file.tensors) {
    MUVLA_CHECK(state.count(name), "{}: tensor '{}' does not exist in the model (wrong model "
                "config for this checkpoint?)", source, name);
  }
  auto fresh_ok = [&](const std::string& name) {
    return std::find(options.fresh_if_mismatched.begin(), options.fresh_if_mismatched.end(),
                     name) != options.fresh_if_mismatched.end();
  };
  std::vector<std::string> fresh;
  torch::NoGradGuard no_grad;
  for (auto& [name, t] : state) {
    auto it = file.tensors.find(name);
    const bool absent = it == file.tensors.end();
    if (fresh_ok(name) && (absent || it->second.shape != t.sizes().vec())) {
      fresh.push_back(fmt::format("{} ({}, model shape {})", name,
                                  absent ? "absent from the file"
                                         : "file shape " + ShapeStr(it->second.shape),
                                  ShapeStr(t.sizes().vec())));
      continue;
    }
    if (absent) {
      const bool lora = name.find("lora_") != std::string::npos;
      MUVLA_CHECK(options.allow_missing_lora && lora, "{}: tensor '{}' is missing from the checkpoint",
                  source, name);
      continue;
    }
    const core::TensorData& d = it->second;
    MUVLA_CHECK(d.shape == t.sizes().vec(), "{}: tensor '{}' has shape {} in the file but {} in the model",
                source, name, ShapeStr(d.shape), ShapeStr(t.sizes().vec()));
    MUVLA_CHECK(ToScalar(d.dtype) == t.scalar_type(),
                "{}: tensor '{}' has dtype {} in the file but {} in the model", source, name,
                core::DTypeName(d.dtype), c10::toString(t.scalar_type()));
    const torch::Tensor value = FromTensorData(d);
    if (value.is_floating_point()) {
      const torch::Tensor bad = torch::logical_not(torch::isfinite(value));
      const int64_t n_bad = bad.sum().item<int64_t>();
      if (n_bad > 0) {
        const int64_t first = bad.flatten().nonzero()[0][0].item<int64_t>();
        MUVLA_FAIL("{}: tensor '{}' holds {} non-finite value{} (the first at flat index {}: {}); "
                   "the checkpoint is corrupt or training diverged", source, name, n_bad,
                   n_bad > 1 ? "s" : "", first, value.flatten()[first].item<double>());
      }
    }
    t.copy_(value.to(t.device()));
  }
  return fresh;
}

}  // namespace muvla::model
