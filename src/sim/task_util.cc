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

core::Action ActionFromVector(const std::vector<float>& values) {
  MUVLA_CHECK(values.size() == size_t(core::kActionDim),
              "action has {} values, expected {} [dx, dy, dz, droll, dpitch, dyaw, gripper]",
              values.size(), core::kActionDim);
  core::Action a;
  for (int i = 0; i < core::kActionDim; ++i) {
    MUVLA_CHECK(std::isfinite(values[i]), "action[{}] is {} (must be finite)", i, values[i]);
    a[i] = values[i];
  }
  return a;
}

}  // namespace muvla::sim
