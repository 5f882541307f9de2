// Process-wide settings every muvla executable wants before it computes anything.
#pragma once

#include <string>

namespace muvla::core {

// - One threading layer: libtorch's intra-op threads parallelise, so OpenBLAS's own pool is set
//   to one thread unless OPENBLAS_NUM_THREADS says otherwise (nested pools oversubscribe the
//   cores and run slower, docs/PERFORMANCE.md).
// - glibc malloc keeps freed blocks up to 32 MiB in the heap instead of unmapping them, and trims
//   the heap only above 256 MiB. A training step allocates and frees the same activation-sized
//   blocks thousands of times; by default each becomes an mmap/munmap pair whose pages the kernel
//   zeroes again: 1.3-1.5x slower training on this machine (docs/PERFORMANCE.md). Explicit
//   MALLOC_MMAP_THRESHOLD_ / MALLOC_TRIM_THRESHOLD_ environment settings are left alone.
// Idempotent; call it first in main().
void ConfigureProcess();

// libgomp, the OpenMP runtime of libtorch's intra-op pool (and of oneDNN's bfloat16 kernels),
// reads OMP_WAIT_POLICY once, when it loads. Unset, its idle threads spin at every barrier: next
// to another busy process on a 2-core machine a 2-thread training then runs 2.6x slower than
// alone, and slower than it would with one thread. PASSIVE puts them to sleep instead: beside a
// busy process it runs within ~1.1x of the one-thread time, at a cost when alone
// (docs/PERFORMANCE.md, "Under load"). When OMP_WAIT_POLICY is unset this sets it to PASSIVE and
// re-executes the program (/proc/self/exe, the same arguments and pid, the environment plus that
// variable); an explicit value (ACTIVE on a dedicated machine) is kept. Returns when nothing had
// to change, or when the exec failed (the program then runs as before). Call it first in main().
void ReexecWithPassiveThreadWaits(char** argv);

// While one is alive, SIGTERM, SIGINT and SIGHUP do not kill the process: the first sets
// received() and the long command polls it at a safe point (a training step's end, an
// episode's end), saves what it has and stops with core::Interrupted. A second such signal ends
// the process at once (the signal's default action). Nested objects share the first one's
// handlers; the outermost restores the previous ones. A SIGHUP that the process was started to
// ignore (nohup) stays ignored.
class StopSignals {
 public:
  StopSignals();
  ~StopSignals();
  StopSignals(const StopSignals&) = delete;
  StopSignals& operator=(const StopSignals&) = delete;
  // the first stop signal received since the outermost live object was made (0: none, and
  // always 0 while no object lives)
  static int received();
};

// A child process started with MUVLA_STOP_WITH_PARENT=<the parent's pid> in its environment
// (muvla reproduce's training children) gets SIGTERM when that parent dies, even of SIGKILL, so
// that no training outlives the command that started it; it gets one at once when the parent
// is already gone. The kernel repeats that signal as each thread of the parent exits: under
// StopSignals the repeats are the same stop request, not a second signal. A no-op without the variable. Linux only (prctl PR_SET_PDEATHSIG).
void StopWithParent();

// The hardware threads of this machine (std::thread::hardware_concurrency), at least 1.
int Cores();

// The threads of OpenBLAS's own pool in this process (openblas_get_num_threads), or -1 when
// OpenBLAS is not the BLAS loaded. Recorded in a run's cost.json: anything but 1 beside
// libtorch's intra-op threads oversubscribes the cores.
int BlasThreads();

// `arg` as one POSIX shell word: unchanged when it holds only [A-Za-z0-9_./=:,+-@%], else in
// single quotes (an embedded quote as '\''). For recording commands a person can paste.
std::string ShellQuote(const std::string& arg);

// The current UTC time as "YYYY-MM-DDTHH:MM:SSZ".
std::string UtcTimestamp();

}  // namespace muvla::core
