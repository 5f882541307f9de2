#include "core/json_file.h"

#include "core/error.h"
#include "core/files.h"

namespace muvla::core {

nlohmann::json ReadJsonFile(const std::string& path) {
  const std::string text = ReadFile(path);
  try {
    return nlohmann::json::parse(text);
  } catch (const nlohmann::json::exception& e) {
    MUVLA_FAIL("{}: not valid JSON: {}", path, e.what());
  }
}

namespace detail {

void JsonFieldTypeError(const std::string& source, const std::string& key, const char* want,
                        const nlohmann::json& got) {
  std::string shown = got.dump();
  if (shown.size() > 60) shown = shown.substr(0, 57) + "...";
  MUVLA_FAIL("{}: field '{}' must be {}, got {} (a {})", source, key, want, shown, got.type_name());
}

void JsonFieldRangeError(const std::string& source, const std::string& key,
                         const nlohmann::json& got, const std::string& range) {
  MUVLA_FAIL("{}: field '{}' = {} is out of range {}", source, key, got.dump(), range);
}

}  // namespace detail

}  // namespace muvla::core
