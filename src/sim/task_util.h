// Boundary helpers for the Task contract: parsing task parameters from the command line and
// turning untyped action vectors (from files, policies, bindings) into checked core::Actions.
#pragma once

#include <string>
#include <vector>

#include "core/observation.h"
#include "sim/task.h"

namespace muvla::sim {

// "key=value" strings -> TaskParams. A missing '=', an empty key or a non-numeric value is an
// Error quoting the argument. Whether the key is known is checked by the task itself.
TaskParams ParseTaskParams(const std::vector<std::string>& args);

// A 7-element vector -> Action. Wrong length or a non-finite entry -> Error naming the index.
core::Action ActionFromVector(const std::vector<float>& values);

}  // namespace muvla::sim
