#include "sim/task_util.h"

#include <cmath>
#include <cstdlib>

#include "core/error.h"

namespace muvla::sim {

TaskParams ParseTaskParams(const std::vector<std::string>& args) {
  TaskParams params;
  for (const std::string& arg : args) {
    const size_t eq = arg.find('=');
    MUVLA_CHECK(eq != std::string::npos && eq > 0,
                "task parameter '{}' is not of the form key=value (e.g. cue_steps=10)", arg);
    const std::string key = arg.substr(0, eq);
    const std::string text = arg.substr(eq + 1);
    char* end = nullptr;
    const double value = std::strtod(text.c_str(), &end);
    MUVLA_CHECK(!text.empty() && end && *end == '\0' && std::isfinite(value),
                "task parameter '{}': value '{}' is not a finite number", key, text);
    params[key] = value;
  }
  return params;
}

}  // namespace muvla::sim
