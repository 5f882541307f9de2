// One function per subcommand; each lives in its own cmd_<name>.cc and only parses options
// and calls the layers. main.cc lists them explicitly.
#pragma once

#include <CLI/CLI.hpp>

namespace muvla::cli {

void AddTasksCommand(CLI::App& app);
void AddRenderCommand(CLI::App& app);
void AddCollectCommand(CLI::App& app);
void AddEvalCommand(CLI::App& app);
void AddTrainCommand(CLI::App& app);
void AddTableCommand(CLI::App& app);
void AddReproduceCommand(CLI::App& app);
void AddReleaseCommand(CLI::App& app);

}  // namespace muvla::cli
