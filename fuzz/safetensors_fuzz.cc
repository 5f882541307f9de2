// libFuzzer target for core::ParseSafetensors. Contract under test: any byte string either
// parses or throws core::Error; nothing else escapes, nothing reads out of bounds (ASan), and
// a file that parses re-serialises to a file that parses to the same tensors.
#include <cstdint>
#include <cstdlib>
#include <string>

#include "core/error.h"
#include "core/safetensors.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  using namespace muvla::core;
  SafetensorsFile file;
  try {
    file = ParseSafetensors(data, size, "fuzz");
  } catch (const Error&) {
    return 0;
  }
  std::string again = SerializeSafetensors(file);
  SafetensorsFile back =
      ParseSafetensors(reinterpret_cast<const uint8_t*>(again.data()), again.size(), "again");
  if (back.tensors.size() != file.tensors.size() || back.metadata != file.metadata) std::abort();
  for (const auto& [name, t] : file.tensors) {
    const TensorData& u = back.at(name);
    if (u.bytes != t.bytes || u.shape != t.shape || u.dtype != t.dtype) std::abort();
  }
  return 0;
}
