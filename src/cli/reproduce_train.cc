#include "cli/reproduce_train.h"

#include <fcntl.h>
#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <chrono>
#include <csignal>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <functional>
#include <map>
#include <set>
#include <thread>

#include <fmt/format.h>
#include <fmt/ranges.h>

#include "cli/preset.h"
#include "core/error.h"
#include "core/files.h"
#include "core/process.h"
#include "train/checkpoint.h"

namespace muvla::cli {

namespace {

namespace fs = std::filesystem;

// Starts `muvla train` (this executable) for one condition, stdout and stderr appended to
// `log_path`. The child's OMP_NUM_THREADS is its intra-op thread count; OPENBLAS_NUM_THREADS is
// passed on only as this process got it, so that core::ConfigureProcess keeps OpenBLAS's own
// pool at one thread (a BLAS pool beside the intra-op threads oversubscribes the cores: the
// chain heads ran 2.6x slower, docs/PERFORMANCE.md).
pid_t SpawnTrain(const TrainRequest& req, int threads, const std::string& log_path) {
  const std::string exe = fs::read_symlink("/proc/self/exe").string();
  std::vector<std::string> args = TrainCommandArgs(req, threads);
  args.insert(args.begin(), exe);
  std::vector<std::string> env;
  for (char** e = environ; *e != nullptr; ++e) {
    const std::string v = *e;
    if (v.rfind("OMP_NUM_THREADS=", 0) != 0 && v.rfind("MUVLA_STOP_WITH_PARENT=", 0) != 0)
      env.push_back(v);
  }
  env.push_back("MUVLA_STOP_WITH_PARENT=" + std::to_string(getpid()));  // core::StopWithParent
  if (threads > 0) env.push_back("OMP_NUM_THREADS=" + std::to_string(threads));
  std::vector<char*> argv, envp;
  for (std::string& a : args) argv.push_back(a.data());
  argv.push_back(nullptr);
  for (std::string& e : env) envp.push_back(e.data());
  envp.push_back(nullptr);

  posix_spawn_file_actions_t fa;
  posix_spawn_file_actions_init(&fa);
  posix_spawn_file_actions_addopen(&fa, STDOUT_FILENO, log_path.c_str(),
                                   O_WRONLY | O_CREAT | O_APPEND, 0644);
  posix_spawn_file_actions_adddup2(&fa, STDOUT_FILENO, STDERR_FILENO);
  pid_t pid = 0;
  // /proc/self/exe is this process's own image even when the file was rebuilt meanwhile
  const int rc = posix_spawn(&pid, "/proc/self/exe", &fa, nullptr, argv.data(), envp.data());
  posix_spawn_file_actions_destroy(&fa);
  MUVLA_CHECK(rc == 0, "cannot start '{} train' for {}: {}", exe, req.out, std::strerror(rc));
  return pid;
}

// The last non-empty line of a log file ("" when there is none).
std::string LastLogLine(const std::string& path) {
  if (!core::FileExists(path)) return "";
  const std::string text = core::ReadFile(path);
  size_t end = text.find_last_not_of("\r\n");
  if (end == std::string::npos) return "";
  const size_t start = text.find_last_of("\r\n", end);
  return text.substr(start == std::string::npos ? 0 : start + 1,
                     end - (start == std::string::npos ? 0 : start + 1) + 1);
}

}  // namespace

void TrainInParallel(std::vector<PendingTrain> pending, int parallel, int threads,
                     const std::string& runs_dir, StageLog* log) {
  // priority: the batches left on the longest chain from the job on (its own, then those of the
  // conditions that start from it), so a long chain does not start last
  std::map<std::string, int64_t> chain;
  std::function<int64_t(const PendingTrain&)> chain_batches = [&](const PendingTrain& job) {
    auto it = chain.find(job.name);
    if (it != chain.end()) return it->second;
    int64_t longest = 0;
    for (const PendingTrain& o : pending)
      if (o.init == job.name) longest = std::max(longest, chain_batches(o));
    return chain[job.name] = job.batches + longest;
  };
  for (const PendingTrain& job : pending) chain_batches(job);
  std::stable_sort(pending.begin(), pending.end(), [&](const PendingTrain& a, const PendingTrain& b) {
    return chain.at(a.name) > chain.at(b.name);
  });
  const int all_threads = threads > 0 ? threads : core::Cores();
  const int shared_threads = std::max(1, all_threads / parallel);
  core::MakeDirs(runs_dir);
  struct Running {
    pid_t pid;
    const PendingTrain* job;
    std::string log_path;
    StageLog::Stage stage;
  };
  std::vector<Running> running;
  std::vector<std::string> failed;
  std::vector<bool> started(pending.size(), false);
  size_t left = pending.size();                          // not started yet
  std::set<std::string> unfinished = Names(pending);  // to train or training
  auto last_report = std::chrono::steady_clock::now();
  const core::StopSignals stop;
  while (left > 0 || !running.empty()) {
    if (stop.received() != 0) {
      for (const Running& r : running) kill(r.pid, SIGTERM);
      for (const Running& r : running) {
        int status = 0;
        while (waitpid(r.pid, &status, 0) < 0 && errno == EINTR) {
        }
        log->Finish(r.stage, "stopped (signal " + std::to_string(stop.received()) + ")");
      }
      throw core::Interrupted(
          fmt::format("reproduce interrupted by signal {}: stopped {} training child process{} "
                      "(each saved a checkpoint; rerun to resume)",
                      int(stop.received()), running.size(), running.size() == 1 ? "" : "es"),
          stop.received());
    }
    while (int(running.size()) < parallel) {  // start what is ready, until nothing changes
      const size_t i = NextReady(pending, started, unfinished);
      if (i == pending.size()) break;
      const PendingTrain& job = pending[i];
      started[i] = true;
      --left;
      if (std::find(failed.begin(), failed.end(), job.init) != failed.end()) {
        StageLog::Stage skipped = log->Start("train " + job.name);
        log->Finish(skipped, "FAILED: not started, its init " + job.init + " failed");
        failed.push_back(job.name);
        unfinished.erase(job.name);  // its own dependants are decided on the next pass
        continue;
      }
      Running r;
      r.job = &job;
      r.log_path = runs_dir + "/" + job.name + ".log";
      const int child_threads = TrainsAlone(pending, i) ? all_threads : shared_threads;
      r.stage = log->Start(fmt::format("train {} (child process, {} thread{}, log {})", job.name,
                                       child_threads, child_threads == 1 ? "" : "s", r.log_path));
      r.stage.what = "train " + job.name;
      r.pid = SpawnTrain(job.req, child_threads, r.log_path);
      running.push_back(r);
    }
    int status = 0;
    const pid_t done = waitpid(-1, &status, WNOHANG);
    MUVLA_CHECK(done >= 0 || errno == EINTR, "waitpid: {}", std::strerror(errno));
    auto it = std::find_if(running.begin(), running.end(),
                           [&](const Running& r) { return r.pid == done; });
    if (done > 0 && it != running.end()) {
      if (WIFEXITED(status) && WEXITSTATUS(status) == 0) {
        log->Finish(it->stage, "checkpoint " + train::ResolveCheckpoint(it->job->req.out));
      } else {
        const std::string why = WIFEXITED(status)
                                    ? fmt::format("exit status {}", WEXITSTATUS(status))
                                    : fmt::format("signal {}", WTERMSIG(status));
        log->Finish(it->stage, fmt::format("FAILED ({}): {}; see {}", why,
                                           LastLogLine(it->log_path), it->log_path));
        failed.push_back(it->job->name);
      }
      unfinished.erase(it->job->name);
      running.erase(it);
      continue;
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(200));
    if (std::chrono::steady_clock::now() - last_report > std::chrono::seconds(60)) {
      last_report = std::chrono::steady_clock::now();
      for (const Running& r : running) {
        std::printf("  %s: %s\n", r.job->name.c_str(), LastLogLine(r.log_path).substr(0, 110).c_str());
      }
      std::fflush(stdout);
    }
  }
  MUVLA_CHECK(failed.empty(), "training failed for {} (logs in {}/<condition>.log)",
              fmt::join(failed, ", "), runs_dir);
}

}  // namespace muvla::cli
