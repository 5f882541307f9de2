// safetensors reader and writer. The reader applies every check of
// docs/spec formats-and-platform.md §1.2 and names the source, the tensor and what differs:
//   1. 8 + N <= file size, N <= 100 000 000
//   2. header = UTF-8 JSON object starting with '{'; "__metadata__" is a string -> string map
//   3. known dtype; shape entries are non-negative integers
//   4. begin <= end <= buffer size and end - begin == numel * itemsize
//   5. sorted by begin, tensors neither overlap nor leave gaps (as the reference implementation)
//   6. file size == 8 + N + buffer size
//   7. unique names (duplicate keys found with a parser callback; nlohmann keeps the last one)
#include "core/safetensors.h"

#include <algorithm>
#include <cstring>
#include <limits>
#include <vector>

#include <nlohmann/json.hpp>

#include "core/error.h"
#include "core/files.h"

namespace muvla::core {

namespace {

using json = nlohmann::json;

constexpr uint64_t kMaxHeaderSize = 100000000;

struct DTypeInfo {
  DType dtype;
  const char* name;
  size_t size;
};

constexpr DTypeInfo kDTypes[] = {
    {DType::kBool, "BOOL", 1}, {DType::kU8, "U8", 1},   {DType::kI8, "I8", 1},
    {DType::kI16, "I16", 2},   {DType::kU16, "U16", 2}, {DType::kF16, "F16", 2},
    {DType::kBF16, "BF16", 2}, {DType::kI32, "I32", 4}, {DType::kU32, "U32", 4},
    {DType::kF32, "F32", 4},   {DType::kF64, "F64", 8}, {DType::kI64, "I64", 8},
    {DType::kU64, "U64", 8},
};

std::string ValidDTypeNames() {
  std::string out;
  for (const DTypeInfo& d : kDTypes) out += (out.empty() ? "" : ", ") + std::string(d.name);
  return out;
}

// numel of `shape`, or -1 when the product overflows int64.
int64_t CheckedNumel(const std::vector<int64_t>& shape) {
  int64_t n = 1;
  for (int64_t d : shape) {
    if (d != 0 && n > std::numeric_limits<int64_t>::max() / d) return -1;
    n *= d;
  }
  return n;
}

std::string ShapeString(const std::vector<int64_t>& shape) {
  std::string s = "[";
  for (size_t i = 0; i < shape.size(); ++i) s += (i ? ", " : "") + std::to_string(shape[i]);
  return s + "]";
}

// Reads a JSON number that must be a non-negative integer.
bool AsNonNegativeInt(const json& v, uint64_t* out) {
  if (v.is_number_unsigned()) {
    *out = v.get<uint64_t>();
    return true;
  }
  if (v.is_number_integer() && v.get<int64_t>() >= 0) {
    *out = uint64_t(v.get<int64_t>());
    return true;
  }
  return false;
}

struct Entry {
  std::string name;
  uint64_t begin = 0;
  uint64_t end = 0;
};

}  // namespace

const char* DTypeName(DType dtype) {
  for (const DTypeInfo& d : kDTypes) {
    if (d.dtype == dtype) return d.name;
  }
  MUVLA_FAIL("DTypeName: invalid dtype value {}", int(dtype));
}

size_t DTypeSize(DType dtype) {
  for (const DTypeInfo& d : kDTypes) {
    if (d.dtype == dtype) return d.size;
  }
  MUVLA_FAIL("DTypeSize: invalid dtype value {}", int(dtype));
}

DType DTypeFromName(const std::string& name) {
  for (const DTypeInfo& d : kDTypes) {
    if (name == d.name) return d.dtype;
  }
  MUVLA_FAIL("unknown or unsupported safetensors dtype '{}' (supported: {})", name,
             ValidDTypeNames());
}

int64_t TensorData::numel() const {
  int64_t n = 1;
  for (int64_t d : shape) n *= d;
  return n;
}

TensorData MakeTensor(DType dtype, std::vector<int64_t> shape, const void* data) {
  TensorData t;
  t.dtype = dtype;
  t.shape = std::move(shape);
  for (int64_t d : t.shape)
    MUVLA_CHECK(d >= 0, "MakeTensor: negative dim in shape {}", ShapeString(t.shape));
  int64_t numel = CheckedNumel(t.shape);
  MUVLA_CHECK(numel >= 0, "MakeTensor: shape {} overflows", ShapeString(t.shape));
  size_t bytes = size_t(numel) * DTypeSize(dtype);
  t.bytes.resize(bytes);
  if (bytes > 0) {
    MUVLA_CHECK(data != nullptr, "MakeTensor: null data for shape {}", ShapeString(t.shape));
    std::memcpy(t.bytes.data(), data, bytes);
  }
  return t;
}

const TensorData& SafetensorsFile::at(const std::string& name) const {
  auto it = tensors.find(name);
  if (it != tensors.end()) return it->second;
  std::string names;
  for (const auto& [n, t] : tensors) names += (names.empty() ? "" : ", ") + n;
  MUVLA_FAIL("no tensor '{}' (tensors: {})", name, names.empty() ? "none" : names);
}

namespace {
SafetensorsFile ParseChecked(const uint8_t* data, size_t size, const std::string& source,
                             bool copy_bytes) {
  static_assert(sizeof(uint64_t) == 8, "uint64_t must be 8 bytes");

  // 1. header size
  MUVLA_CHECK(size >= 8,
              "{}: safetensors: truncated file: {} bytes, need at least 8 for the "
              "header size",
              source, size);
  uint64_t n = 0;
  for (int i = 7; i >= 0; --i) n = (n << 8) | data[i];
  MUVLA_CHECK(n <= kMaxHeaderSize,
              "{}: safetensors: header size {} exceeds the limit of {} "
              "bytes (not a safetensors file?)",
              source, n, kMaxHeaderSize);
  MUVLA_CHECK(8 + n <= size,
              "{}: safetensors: truncated file: header size says {} bytes but "
              "only {} follow the 8-byte prefix",
              source, n, size - 8);
  const size_t buffer_size = size - 8 - size_t(n);
  const char* header = reinterpret_cast<const char*>(data + 8);

  // 2. JSON object, duplicate keys detected while parsing
  MUVLA_CHECK(n >= 2 && header[0] == '{',
              "{}: safetensors: header must be a JSON object "
              "starting with '{{'",
              source);
  std::vector<std::vector<std::string>> open_objects;
  std::string duplicate;
  auto callback = [&](int depth, json::parse_event_t event, json& parsed) {
    if (event == json::parse_event_t::object_start) {
      open_objects.emplace_back();
    } else if (event == json::parse_event_t::object_end) {
      if (!open_objects.empty()) open_objects.pop_back();
    } else if (event == json::parse_event_t::key && !open_objects.empty()) {
      std::string key = parsed.get<std::string>();
      auto& keys = open_objects.back();
      if (duplicate.empty() && std::find(keys.begin(), keys.end(), key) != keys.end()) {
        duplicate = depth <= 1 ? key : key + " (nested)";
      }
      keys.push_back(std::move(key));
    }
    return true;
  };
  json root;
  try {
    root = json::parse(header, header + n, callback, /*allow_exceptions=*/true);
  } catch (const json::exception& e) {
    MUVLA_FAIL("{}: safetensors: header is not valid JSON: {}", source, e.what());
  }
  MUVLA_CHECK(duplicate.empty(), "{}: safetensors: duplicate key '{}' in the header", source,
              duplicate);
  MUVLA_CHECK(root.is_object(), "{}: safetensors: header must be a JSON object", source);

  SafetensorsFile file;
  std::vector<Entry> entries;
  for (auto it = root.begin(); it != root.end(); ++it) {
    const std::string& name = it.key();
    const json& value = it.value();
    if (name == "__metadata__") {
      MUVLA_CHECK(value.is_object(),
                  "{}: safetensors: __metadata__ must be an object of "
                  "strings, got {}",
                  source, value.type_name());
      for (auto m = value.begin(); m != value.end(); ++m) {
        MUVLA_CHECK(m.value().is_string(),
                    "{}: safetensors: __metadata__ value for '{}' must be "
                    "a string, got {}",
                    source, m.key(), m.value().type_name());
        file.metadata[m.key()] = m.value().get<std::string>();
      }
      continue;
    }

    // 3. entry fields
    MUVLA_CHECK(value.is_object(), "{}: safetensors: tensor '{}': entry must be an object, got {}",
                source, name, value.type_name());
    for (auto f = value.begin(); f != value.end(); ++f) {
      MUVLA_CHECK(f.key() == "dtype" || f.key() == "shape" || f.key() == "data_offsets",
                  "{}: safetensors: tensor '{}': unexpected field '{}'", source, name, f.key());
    }
    auto dtype_it = value.find("dtype");
    MUVLA_CHECK(dtype_it != value.end() && dtype_it->is_string(),
                "{}: safetensors: tensor '{}': missing or non-string 'dtype'", source, name);
    TensorData tensor;
    try {
      tensor.dtype = DTypeFromName(dtype_it->get<std::string>());
    } catch (const Error& e) {
      MUVLA_FAIL("{}: safetensors: tensor '{}': {}", source, name, e.what());
    }
    auto shape_it = value.find("shape");
    MUVLA_CHECK(shape_it != value.end() && shape_it->is_array(),
                "{}: safetensors: tensor '{}': missing or non-array 'shape'", source, name);
    for (size_t i = 0; i < shape_it->size(); ++i) {
      uint64_t d = 0;
      bool ok = AsNonNegativeInt((*shape_it)[i], &d) &&
                d <= uint64_t(std::numeric_limits<int64_t>::max());
      MUVLA_CHECK(ok,
                  "{}: safetensors: tensor '{}': shape entry {} is {}, expected a "
                  "non-negative integer",
                  source, name, i, (*shape_it)[i].dump());
      tensor.shape.push_back(int64_t(d));
    }
    auto off_it = value.find("data_offsets");
    MUVLA_CHECK(off_it != value.end() && off_it->is_array() && off_it->size() == 2,
                "{}: safetensors: tensor '{}': 'data_offsets' must be [begin, end]", source, name);
    Entry entry;
    entry.name = name;
    MUVLA_CHECK(
        AsNonNegativeInt((*off_it)[0], &entry.begin) && AsNonNegativeInt((*off_it)[1], &entry.end),
        "{}: safetensors: tensor '{}': data_offsets {} must be non-negative integers", source, name,
        off_it->dump());

    // 4. offsets against the buffer and the dtype/shape
    MUVLA_CHECK(entry.begin <= entry.end,
                "{}: safetensors: tensor '{}': data_offsets [{}, {}] "
                "have begin > end",
                source, name, entry.begin, entry.end);
    MUVLA_CHECK(entry.end <= buffer_size,
                "{}: safetensors: tensor '{}': data_offsets [{}, {}] "
                "run past the end of the {}-byte buffer (file truncated?)",
                source, name, entry.begin, entry.end, buffer_size);
    int64_t numel = CheckedNumel(tensor.shape);
    size_t itemsize = DTypeSize(tensor.dtype);
    MUVLA_CHECK(numel >= 0 && uint64_t(numel) <= std::numeric_limits<uint64_t>::max() / itemsize,
                "{}: safetensors: tensor '{}': shape {} overflows", source, name,
                ShapeString(tensor.shape));
    uint64_t expect = uint64_t(numel) * itemsize;
    MUVLA_CHECK(entry.end - entry.begin == expect,
                "{}: safetensors: tensor '{}': {} bytes in "
                "data_offsets [{}, {}], but {} {} needs {} x {} = {} bytes",
                source, name, entry.end - entry.begin, entry.begin, entry.end,
                DTypeName(tensor.dtype), ShapeString(tensor.shape), numel, itemsize, expect);
    entries.push_back(entry);
    file.tensors.emplace(name, std::move(tensor));
  }

  // 5. packed: sorted by begin, each tensor starts where the previous one ended
  std::sort(entries.begin(), entries.end(), [](const Entry& a, const Entry& b) {
    return a.begin != b.begin ? a.begin < b.begin : a.end < b.end;
  });
  uint64_t cursor = 0;
  for (size_t i = 0; i < entries.size(); ++i) {
    const Entry& e = entries[i];
    if (e.begin < cursor) {
      MUVLA_FAIL("{}: safetensors: tensor '{}' (bytes [{}, {})) overlaps tensor '{}' (ends at {})",
                 source, e.name, e.begin, e.end, entries[i - 1].name, cursor);
    }
    MUVLA_CHECK(e.begin == cursor,
                "{}: safetensors: gap of {} bytes before tensor '{}' (bytes "
                "[{}, {})); tensors must be packed",
                source, e.begin - cursor, e.name, e.begin, e.end);
    cursor = e.end;
  }

  // 6. file size
  MUVLA_CHECK(cursor == buffer_size,
              "{}: safetensors: file size mismatch: {} bytes, but "
              "8 + header {} + tensor data {} = {}",
              source, size, n, cursor, 8 + n + cursor);

  // where each tensor's bytes lie in the file image, and (copy_bytes) a copy of them
  for (const Entry& e : entries) {
    TensorData& t = file.tensors.at(e.name);
    t.file_offset = 8 + n + e.begin;
    if (copy_bytes) t.bytes.assign(data + t.file_offset, data + 8 + n + e.end);
  }
  return file;
}

SafetensorsFile Parse(const uint8_t* data, size_t size, const std::string& source,
                      bool copy_bytes) {
  // every check throws Error; a JSON library exception past parsing would be a bug, but it is
  // still reported as an Error naming the source rather than escaping as another type
  try {
    return ParseChecked(data, size, source, copy_bytes);
  } catch (const json::exception& e) {
    MUVLA_FAIL("{}: safetensors: malformed header: {}", source, e.what());
  }
}
}  // namespace

SafetensorsFile ParseSafetensors(const uint8_t* data, size_t size, const std::string& source) {
  return Parse(data, size, source, true);
}

SafetensorsFile ParseSafetensorsLayout(const uint8_t* data, size_t size,
                                       const std::string& source) {
  return Parse(data, size, source, false);
}

SafetensorsFile ReadSafetensors(const std::string& path) {
  // mapped, so the tensor bytes are copied once (out of the page cache), not twice
  const std::shared_ptr<const MappedFile> file = MappedFile::Open(path);
  return ParseSafetensors(file->data(), file->size(), path);
}

std::string SerializeSafetensors(const SafetensorsFile& file) {
  json header = json::object();
  uint64_t offset = 0;
  for (const auto& [name, t] : file.tensors) {
    MUVLA_CHECK(name != "__metadata__",
                "SerializeSafetensors: '__metadata__' is reserved and "
                "cannot name a tensor");
    int64_t numel = CheckedNumel(t.shape);
    MUVLA_CHECK(numel >= 0, "SerializeSafetensors: tensor '{}': bad shape {}", name,
                ShapeString(t.shape));
    for (int64_t d : t.shape) {
      MUVLA_CHECK(d >= 0, "SerializeSafetensors: tensor '{}': negative dim in shape {}", name,
                  ShapeString(t.shape));
    }
    size_t expect = size_t(numel) * DTypeSize(t.dtype);
    MUVLA_CHECK(t.bytes.size() == expect,
                "SerializeSafetensors: tensor '{}': {} bytes, but {} "
                "{} needs {}",
                name, t.bytes.size(), DTypeName(t.dtype), ShapeString(t.shape), expect);
    header[name] = {{"dtype", DTypeName(t.dtype)},
                    {"shape", t.shape},
                    {"data_offsets", {offset, offset + expect}}};
    offset += expect;
  }
  if (!file.metadata.empty()) header["__metadata__"] = file.metadata;

  std::string text = header.dump();
  text.append((8 - text.size() % 8) % 8, ' ');
  std::string out;
  out.reserve(8 + text.size() + offset);
  uint64_t n = text.size();
  for (int i = 0; i < 8; ++i) out.push_back(char((n >> (8 * i)) & 0xff));
  out += text;
  for (const auto& [name, t] : file.tensors) {
    out.append(reinterpret_cast<const char*>(t.bytes.data()), t.bytes.size());
  }
  return out;
}

void WriteSafetensors(const std::string& path, const SafetensorsFile& file) {
  WriteFileAtomic(path, SerializeSafetensors(file));
}

}  // namespace muvla::core
