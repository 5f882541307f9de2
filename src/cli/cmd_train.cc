// placeholder until the subcommand lands
#include "cli/commands.h"
namespace muvla::cli {
void AddTrainCommand(CLI::App& app) { (void)app; }
}  // namespace muvla::cli
