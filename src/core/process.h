// Process-wide settings every muvla executable wants before it computes anything.
#pragma once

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

}  // namespace muvla::core
