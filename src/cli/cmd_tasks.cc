// muvla tasks [--json]: the task registry (name, family, horizon, instruction).
#include <cstdio>

#include <nlohmann/json.hpp>

#include "cli/commands.h"
#include "sim/task.h"

namespace muvla::cli {

namespace {

struct TasksArgs {
  bool json = false;
};

void RunTasks(const TasksArgs& args) {
  nlohmann::json list = nlohmann::json::array();
  if (!args.json) std::printf("%-34s %-22s %7s  %s\n", "name", "family", "horizon", "instruction");
  for (const sim::TaskEntry& entry : sim::Registry()) {
    const std::unique_ptr<sim::Task> task = entry.make({});
    const sim::TaskSpec& spec = task->spec();
    if (args.json) {
      nlohmann::json params = nlohmann::json::object();
      for (const auto& [k, v] : spec.params) params[k] = v;
      list.push_back({{"name", spec.name},
                      {"family", spec.family},
                      {"horizon", spec.horizon},
                      {"instruction", spec.instruction},
                      {"cameras", spec.cameras},
                      {"image_size", spec.image_size},
                      {"success_terminates", spec.success_terminates},
                      {"params", params}});
    } else {
      std::printf("%-34s %-22s %7d  %s\n", spec.name.c_str(), spec.family.c_str(), spec.horizon,
                  spec.instruction.c_str());
    }
  }
  if (args.json) std::printf("%s\n", list.dump(2).c_str());
}

}  // namespace

void AddTasksCommand(CLI::App& app) {
  auto args = std::make_shared<TasksArgs>();
  CLI::App* cmd = app.add_subcommand("tasks", "List the registered tasks");
  cmd->add_flag("--json", args->json, "Print the registry as JSON (with resolved parameters)");
  cmd->callback([args] { RunTasks(*args); });
}

}  // namespace muvla::cli
