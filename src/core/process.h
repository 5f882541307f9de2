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
