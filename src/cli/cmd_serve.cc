// muvla serve --checkpoint RUN [--bind tcp://127.0.0.1:5555] [--chunk N] [--max-sessions N]
//             [--session-timeout S] [--max-request-mib N] [--max-batch N] [--threads N]
//             [--allow-remote]
// A trained checkpoint as a recurrent policy server (serve/server.h; the message schema is
// docs/FORMATS.md "Policy server"; python/muvla/client.py is a client). Listens on loopback only
// unless --allow-remote. Runs until SIGINT / SIGTERM (exit 130 / 143).
#include <cstdio>
#include <memory>
#include <string>

#include <torch/torch.h>

#include "cli/commands.h"
#include "core/error.h"
#include "eval/vla_policy.h"
#include "serve/server.h"
#include "train/checkpoint.h"

namespace muvla::cli {

namespace {

struct ServeArgs {
  std::string checkpoint;
  std::string bind = "tcp://127.0.0.1:5555";
  int chunk = 1;
  bool hard_goal = false;
  std::string compute;
  int max_sessions = 64;
  double session_timeout = 300;
  int max_request_mib = 8;
  int max_batch = 64;
  int threads = 0;
  bool allow_remote = false;
};

void RunServe(const ServeArgs& args) {
  MUVLA_CHECK(args.bind.rfind("tcp://", 0) == 0 || args.bind.rfind("ipc://", 0) == 0,
              "--bind {}: not an address to listen on (tcp://HOST:PORT or ipc://PATH)", args.bind);
  MUVLA_CHECK(args.allow_remote || serve::IsLoopback(args.bind),
              "--bind {} listens beyond this machine: the server has no authentication. Pass "
              "--allow-remote to do it anyway (e.g. on a private robot network)", args.bind);
  if (args.threads > 0) torch::set_num_threads(args.threads);
  eval::VlaPolicyOptions options;
  options.chunk_exec = args.chunk;
  options.hard_goal = args.hard_goal;
  options.compute = args.compute;
  std::unique_ptr<eval::VlaPolicy> policy = eval::LoadVlaPolicy(args.checkpoint, options);
  const train::LoadedCheckpoint& ck = policy->checkpoint();
  serve::ServerOptions so;
  so.max_sessions = args.max_sessions;
  so.session_timeout_s = args.session_timeout;
  so.max_batch = args.max_batch;
  so.limits.max_request_bytes = size_t(args.max_request_mib) << 20;
  serve::PolicyServer server(std::move(policy), so);
  std::fprintf(stderr,
               "muvla serve: %s (step %lld, m = %d, chunk_exec %d) on %s: up to %d sessions, "
               "%g s idle timeout, requests up to %d MiB\n",
               ck.dir.c_str(), (long long)ck.step, ck.model_config.memory_tokens, args.chunk,
               args.bind.c_str(), args.max_sessions, args.session_timeout, args.max_request_mib);
  serve::Serve(server, args.bind, [](const std::string& line) {
    std::fprintf(stderr, "muvla serve: %s\n", line.c_str());
  });
}

}  // namespace

void AddServeCommand(CLI::App& app) {
  auto args = std::make_shared<ServeArgs>();
  CLI::App* cmd = app.add_subcommand(
      "serve", "Serve a checkpoint as a recurrent policy (one memory per client session)");
  cmd->add_option("--checkpoint", args->checkpoint, "Run dir, checkpoint dir or released run")
      ->required();
  cmd->add_option("--bind", args->bind, "ZeroMQ address to listen on")->capture_default_str();
  cmd->add_option("--chunk", args->chunk, "Actions executed per query (1 = receding horizon)")
      ->capture_default_str()
      ->check(AtLeast(1));
  cmd->add_flag("--hard-goal", args->hard_goal, "Goal pointer: its most likely object");
  cmd->add_option("--compute", args->compute,
                  "The dtype of the products, float32 or bfloat16 (default: the checkpoint's)")
      ->check(CLI::IsMember({"float32", "bfloat16"}));
  cmd->add_option("--max-sessions", args->max_sessions, "Recurrent states held at once")
      ->capture_default_str()
      ->check(AtLeast(1));
  cmd->add_option("--session-timeout", args->session_timeout,
                  "Seconds without a request after which a session is freed")
      ->capture_default_str()
      ->check(AtLeast(1));
  cmd->add_option("--max-request-mib", args->max_request_mib, "Largest request (MiB)")
      ->capture_default_str()
      ->check(AtLeast(1));
  cmd->add_option("--max-batch", args->max_batch, "Requests taken into one round")
      ->capture_default_str()
      ->check(AtLeast(1));
  cmd->add_option("--threads", args->threads, "intra-op threads for the forward")
      ->check(AtLeast(0));
  cmd->add_flag("--allow-remote", args->allow_remote, "Allow a --bind beyond loopback");
  cmd->callback([args] { RunServe(*args); });
}

}  // namespace muvla::cli
