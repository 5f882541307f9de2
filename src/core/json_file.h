// A JSON file read whole: errors name the file (missing, unreadable, or not valid JSON).
#pragma once

#include <string>

#include <nlohmann/json.hpp>

namespace muvla::core {

nlohmann::json ReadJsonFile(const std::string& path);

}  // namespace muvla::core
