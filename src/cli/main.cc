// muvla: one binary, one subcommand per job.
#include <cstdio>
#include <cstdlib>

#include <dlfcn.h>

#include "cli/commands.h"
#include "core/error.h"

// One threading layer: libtorch's intra-op threads parallelise, so OpenBLAS's own pool is set to
// one thread unless the user asked otherwise (nested pools oversubscribe the cores and run
// slower, docs/PERFORMANCE.md).
static void SingleThreadedBlas() {
  if (std::getenv("OPENBLAS_NUM_THREADS") != nullptr) return;
  using SetThreads = void (*)(int);
  if (auto fn = reinterpret_cast<SetThreads>(dlsym(RTLD_DEFAULT, "openblas_set_num_threads"))) fn(1);
}

int main(int argc, char** argv) {
  SingleThreadedBlas();
  CLI::App app{"muvla: recurrent-memory VLA policies and the MIKASA-Robo-VLA memory benchmark"};
  app.require_subcommand(1);
  muvla::cli::AddTasksCommand(app);
  muvla::cli::AddRenderCommand(app);
  muvla::cli::AddCollectCommand(app);
  muvla::cli::AddEvalCommand(app);
  muvla::cli::AddTrainCommand(app);
  muvla::cli::AddTableCommand(app);
  muvla::cli::AddReproduceCommand(app);
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    return app.exit(e);
  } catch (const std::exception& e) {
    std::fprintf(stderr, "muvla: error: %s\n", e.what());
    return 1;
  }
  return 0;
}
