// safetensors reader and writer (https://github.com/huggingface/safetensors, section "Format"):
//   8 bytes   N, uint64 little-endian
//   N bytes   UTF-8 JSON header {"name": {"dtype", "shape", "data_offsets": [begin, end]}, ...,
//             "__metadata__": {string: string}}, padded with spaces to a multiple of 8
//   rest      the byte buffer, tensors packed back to back, little-endian, row-major.
// Files written here load with the standard Python `safetensors` package and vice versa.
// No libtorch here: tensors are raw bytes plus dtype and shape; model code converts.
#pragma once

#include <cstdint>
#include <map>
#include <string>
#include <vector>

namespace muvla::core {

enum class DType { kBool, kU8, kI8, kI16, kU16, kF16, kBF16, kI32, kU32, kF32, kF64, kI64, kU64 };

const char* DTypeName(DType dtype);      // "F32", ...
size_t DTypeSize(DType dtype);           // bytes per element
DType DTypeFromName(const std::string& name);  // throws Error listing the valid names

struct TensorData {
  DType dtype = DType::kF32;
  std::vector<int64_t> shape;
  std::vector<uint8_t> bytes;  // numel * DTypeSize(dtype) bytes, little-endian, row-major
  uint64_t file_offset = 0;    // parsed: where the bytes begin in the file image

  int64_t numel() const;
  template <typename T>
  const T* as() const { return reinterpret_cast<const T*>(bytes.data()); }
  template <typename T>
  T* as() { return reinterpret_cast<T*>(bytes.data()); }
};

// Builds a TensorData from typed values (copies).
TensorData MakeTensor(DType dtype, std::vector<int64_t> shape, const void* data);

struct SafetensorsFile {
  std::map<std::string, TensorData> tensors;           // sorted by name
  std::map<std::string, std::string> metadata;         // the "__metadata__" map

  // Throws Error naming the missing tensor and listing what is there.
  const TensorData& at(const std::string& name) const;
  bool has(const std::string& name) const { return tensors.count(name) != 0; }
};

// Parses a whole file image. Every check of the spec is applied; a violation throws Error
// that names `source` (e.g. the path), the tensor and what is wrong.
SafetensorsFile ParseSafetensors(const uint8_t* data, size_t size,
                                 const std::string& source = "<buffer>");
// The same checks, but no tensor bytes are copied: every TensorData's `bytes` stays empty and
// its bytes are data + file_offset (for reading a mapped file in place).
SafetensorsFile ParseSafetensorsLayout(const uint8_t* data, size_t size,
                                       const std::string& source = "<buffer>");
SafetensorsFile ReadSafetensors(const std::string& path);
// Serialises (header padded to a multiple of 8, tensors sorted by name, packed).
std::string SerializeSafetensors(const SafetensorsFile& file);
// Atomic write (temp file + rename).
void WriteSafetensors(const std::string& path, const SafetensorsFile& file);

}  // namespace muvla::core
