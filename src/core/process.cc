#include "core/process.h"

#include <algorithm>
#include <cstdlib>
#include <string_view>
#include <ctime>

#include <dlfcn.h>
#include <malloc.h>
#include <sys/prctl.h>
#include <unistd.h>

#include <array>
#include <csignal>
#include <thread>

namespace muvla::core {

void ConfigureProcess() {
  if (std::getenv("OPENBLAS_NUM_THREADS") == nullptr) {
    using SetThreads = void (*)(int);
    if (auto fn = reinterpret_cast<SetThreads>(dlsym(RTLD_DEFAULT, "openblas_set_num_threads")))
      fn(1);
  }
  if (std::getenv("MALLOC_MMAP_THRESHOLD_") == nullptr) mallopt(M_MMAP_THRESHOLD, 32 << 20);
  if (std::getenv("MALLOC_TRIM_THRESHOLD_") == nullptr) mallopt(M_TRIM_THRESHOLD, 256 << 20);
}

namespace {

constexpr std::array<int, 3> kStopSignals = {SIGTERM, SIGINT, SIGHUP};
volatile std::sig_atomic_t g_stop_signal = 0;
int g_stop_depth = 0;  // live StopSignals objects (main thread only)
std::array<struct sigaction, kStopSignals.size()> g_previous{};

volatile pid_t g_parent = 0;  // StopWithParent's parent, whose death signals the process

extern "C" void OnStopSignal(int sig, siginfo_t* info, void* /*context*/) {
  // the parent's death signal comes once per exiting thread of the parent: only a stop
  const bool parent_death = g_parent != 0 && info != nullptr && info->si_pid == g_parent;
  if (g_stop_signal != 0 && !parent_death) {  // the second one: the default action, now
    std::signal(sig, SIG_DFL);
    std::raise(sig);
    return;
  }
  if (g_stop_signal == 0) g_stop_signal = sig;
}

}  // namespace

StopSignals::StopSignals() {
  if (g_stop_depth++ > 0) return;
  g_stop_signal = 0;
  struct sigaction sa {};
  sa.sa_sigaction = OnStopSignal;
  sa.sa_flags = SA_SIGINFO;
  sigemptyset(&sa.sa_mask);
  for (size_t i = 0; i < kStopSignals.size(); ++i) {
    sigaction(kStopSignals[i], nullptr, &g_previous[i]);
    // a hangup the process was started to ignore (nohup) stays ignored
    if (kStopSignals[i] == SIGHUP && g_previous[i].sa_handler == SIG_IGN) continue;
    sigaction(kStopSignals[i], &sa, nullptr);
  }
}

StopSignals::~StopSignals() {
  if (--g_stop_depth > 0) return;
  for (size_t i = 0; i < kStopSignals.size(); ++i) sigaction(kStopSignals[i], &g_previous[i], nullptr);
  g_stop_signal = 0;
}

int StopSignals::received() { return g_stop_signal; }

int Cores() { return std::max(1, int(std::thread::hardware_concurrency())); }

void StopWithParent() {
  const char* v = std::getenv("MUVLA_STOP_WITH_PARENT");
  if (v == nullptr || *v == '\0') return;
  char* end = nullptr;
  const long parent = std::strtol(v, &end, 10);
  if (end == v || *end != '\0' || parent <= 1) return;
  g_parent = pid_t(parent);
  ::prctl(PR_SET_PDEATHSIG, SIGTERM);
  if (::getppid() != pid_t(parent)) std::raise(SIGTERM);  // it died before prctl took effect
}

void ReexecWithPassiveThreadWaits(char** argv) {
  if (std::getenv("OMP_WAIT_POLICY") != nullptr) return;
  if (setenv("OMP_WAIT_POLICY", "PASSIVE", /*overwrite=*/0) != 0) return;
  execv("/proc/self/exe", argv);
  // exec failed: this process's libgomp has already read the (unset) policy; say nothing and go
  // on, but do not claim the variable for children that would then differ from this process
  unsetenv("OMP_WAIT_POLICY");
}

int BlasThreads() {
  using GetThreads = int (*)();
  auto fn = reinterpret_cast<GetThreads>(dlsym(RTLD_DEFAULT, "openblas_get_num_threads"));
  return fn != nullptr ? fn() : -1;
}

std::string ShellQuote(const std::string& arg) {
  auto plain = [](char c) {
    return (c >= 'A' && c <= 'Z') || (c >= 'a' && c <= 'z') || (c >= '0' && c <= '9') ||
           std::string_view("_./=:,+-@%").find(c) != std::string_view::npos;
  };
  if (!arg.empty() && std::all_of(arg.begin(), arg.end(), plain)) return arg;
  std::string out = "'";
  for (const char c : arg) out += c == '\'' ? std::string("'\\''") : std::string(1, c);
  return out + "'";
}

std::string UtcTimestamp() {
  const std::time_t now = std::time(nullptr);
  std::tm utc{};
  gmtime_r(&now, &utc);
  char buf[32];
  std::strftime(buf, sizeof buf, "%Y-%m-%dT%H:%M:%SZ", &utc);
  return buf;
}

}  // namespace muvla::core
