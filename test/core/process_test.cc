// core::StopSignals: which stop signals it catches, and what it leaves as it found it.
#include <csignal>

#include <gtest/gtest.h>

#include "core/process.h"

namespace muvla::core {
namespace {

using Handler = void (*)(int);

Handler Disposition(int sig) {
  struct sigaction sa {};
  sigaction(sig, nullptr, &sa);
  return sa.sa_handler;
}

// sets `sig`'s disposition for the test's scope, and puts the default back after
class WithDisposition {
 public:
  WithDisposition(int sig, Handler h) : sig_(sig) { std::signal(sig, h); }
  ~WithDisposition() { std::signal(sig_, SIG_DFL); }

 private:
  int sig_;
};

TEST(StopSignals, CatchesAnInterruptABackgroundJobStartedIgnoring) {
  // a non-interactive shell starts `cmd &` with SIGINT ignored: `kill -INT` must still stop it
  const WithDisposition ignored(SIGINT, SIG_IGN);
  {
    const StopSignals stop;
    EXPECT_EQ(StopSignals::received(), 0);
    std::raise(SIGINT);
    EXPECT_EQ(StopSignals::received(), SIGINT);
  }
  EXPECT_EQ(StopSignals::received(), 0);
  EXPECT_EQ(Disposition(SIGINT), SIG_IGN) << "the previous disposition was not restored";
}

TEST(StopSignals, LeavesAHangupStartedIgnoredIgnored) {
  // nohup: closing the terminal must not stop the training
  const WithDisposition ignored(SIGHUP, SIG_IGN);
  const StopSignals stop;
  std::raise(SIGHUP);
  EXPECT_EQ(StopSignals::received(), 0);
  EXPECT_EQ(Disposition(SIGHUP), SIG_IGN);
}

TEST(StopSignals, CatchesAHangupAndTermination) {
  for (int sig : {SIGHUP, SIGTERM}) {
    const WithDisposition fresh(sig, SIG_DFL);
    const StopSignals stop;
    std::raise(sig);
    EXPECT_EQ(StopSignals::received(), sig) << "signal " << sig;
  }
}

TEST(StopSignals, NestedObjectsShareTheFirstSignal) {
  const StopSignals outer;
  {
    const StopSignals inner;
    std::raise(SIGTERM);
  }
  EXPECT_EQ(StopSignals::received(), SIGTERM) << "the inner object's end cleared the signal";
}

}  // namespace
}  // namespace muvla::core
