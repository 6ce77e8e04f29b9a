// Process-wide allocator tuning for batch work (training, evaluation, sampling).
//
// Sampling and evaluation allocate and free buffers of several MB per window. glibc returns
// freed memory at the top of the heap to the kernel once more than 128 KB is free and serves
// blocks above its mmap threshold from fresh mappings, so every window pays page faults again;
// on the virtual machines we run on a fault costs ~10 µs, which made drawing 1000 samples ten
// times slower than the arithmetic (243 ms against 26 ms, bench/forecast_bench).
#pragma once

namespace foresight {

/// Keeps freed memory in the process for reuse (no trimming; mmap only above 32 MB, glibc's
/// maximum). Call once at start-up, before threads start; the peak resident memory then stays at
/// its high-water mark until exit. A no-op where the C library offers no such control.
void ConfigureAllocatorForBatchWork();

}  // namespace foresight
