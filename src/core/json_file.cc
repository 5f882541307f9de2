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

}  // namespace muvla::core
