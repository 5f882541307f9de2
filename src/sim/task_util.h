// Boundary helper for the Task contract: task parameters from the command line.
#pragma once

#include <string>
#include <vector>

#include "sim/task.h"

namespace muvla::sim {

// "key=value" strings -> TaskParams. A missing '=', an empty key or a non-numeric value is an
// Error quoting the argument. Whether the key is known is checked by the task itself.
TaskParams ParseTaskParams(const std::vector<std::string>& args);

}  // namespace muvla::sim
