// muvla: one binary, one subcommand per job.
#include <cstdio>
#include <set>
#include <string>

#include "cli/commands.h"
#include "core/error.h"
#include "core/process.h"

int main(int argc, char** argv) {
  // the commands that compute for long: their OpenMP threads sleep instead of spinning when
  // they wait, so that they share a busy machine gracefully (the others start once)
  static const std::set<std::string> kLong = {"train", "eval", "collect", "reproduce", "serve",
                                              "release", "diagnose"};
  if (argc > 1 && kLong.count(argv[1])) muvla::core::ReexecWithPassiveThreadWaits(argv);
  muvla::core::ConfigureProcess();
  muvla::core::StopWithParent();
  CLI::App app{"muvla: recurrent-memory VLA policies and the MIKASA-Robo-VLA memory benchmark"};
  app.require_subcommand(1);
  muvla::cli::AddTasksCommand(app);
  muvla::cli::AddRenderCommand(app);
  muvla::cli::AddCollectCommand(app);
  muvla::cli::AddEvalCommand(app);
  muvla::cli::AddTrainCommand(app);
  muvla::cli::AddTableCommand(app);
  muvla::cli::AddReproduceCommand(app);
  muvla::cli::AddReleaseCommand(app);
  muvla::cli::AddServeCommand(app);
  muvla::cli::AddDiagnoseCommand(app);
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    return app.exit(e);
  } catch (const muvla::core::Interrupted& e) {
    std::fprintf(stderr, "muvla: %s\n", e.what());
    return 128 + e.signal();
  } catch (const std::exception& e) {
    std::fprintf(stderr, "muvla: error: %s\n", e.what());
    return 1;
  }
  return 0;
}
