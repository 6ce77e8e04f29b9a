// Implementation of foresight/predictor/allocator.h.
#include "foresight/predictor/allocator.h"

#if __has_include(<malloc.h>)
#include <malloc.h>
#endif

namespace foresight {

void ConfigureAllocatorForBatchWork() {
#if defined(M_TRIM_THRESHOLD) && defined(M_MMAP_THRESHOLD)
  // Setting either threshold also turns off glibc's dynamic adjustment of both.
  mallopt(M_TRIM_THRESHOLD, 1 << 30);
  mallopt(M_MMAP_THRESHOLD, 32 << 20);  // the largest value glibc accepts on 64-bit
#endif
}

}  // namespace foresight
