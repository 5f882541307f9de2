// One function per subcommand; each lives in its own cmd_<name>.cc and only parses options
// and calls the layers. main.cc lists them explicitly.
#pragma once

#include <cstdlib>
#include <string>

#include <CLI/CLI.hpp>

namespace muvla::cli {

// An option check: the value is a number >= `minimum` (CLI11 names the option in the error:
// "--steps: -3 is below the minimum 1"). CLI11's own PositiveNumber prints its range as a
// 300-digit double.
inline CLI::Validator AtLeast(long long minimum) {
  return CLI::Validator(
      [minimum](std::string& value) -> std::string {
        char* end = nullptr;
        const long double v = std::strtold(value.c_str(), &end);
        if (value.empty() || end == nullptr || *end != '\0') return "'" + value + "' is not a number";
        if (v < (long double)minimum) return value + " is below the minimum " + std::to_string(minimum);
        return std::string();
      },
      ">=" + std::to_string(minimum));
}

void AddTasksCommand(CLI::App& app);
void AddRenderCommand(CLI::App& app);
void AddCollectCommand(CLI::App& app);
void AddEvalCommand(CLI::App& app);
void AddTrainCommand(CLI::App& app);
void AddTableCommand(CLI::App& app);
void AddReproduceCommand(CLI::App& app);
void AddReleaseCommand(CLI::App& app);
void AddServeCommand(CLI::App& app);
void AddDiagnoseCommand(CLI::App& app);

}  // namespace muvla::cli
