// placeholder until the subcommand lands
#include "cli/commands.h"
namespace muvla::cli {
void AddEvalCommand(CLI::App& app) { (void)app; }
}  // namespace muvla::cli
