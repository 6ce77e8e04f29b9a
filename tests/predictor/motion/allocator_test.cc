// Tests predictor/src/motion/allocator.cc: after ConfigureAllocatorForBatchWork, memory freed by
// one window's worth of sample buffers stays in the process for the next window instead of
// going back to the kernel (which cost a page fault per 4 KB on every window).
#include "foresight/predictor/allocator.h"

#include <gtest/gtest.h>

#include <cstdlib>
#include <vector>

#include "common/asan.h"

#if __has_include(<malloc.h>)
#include <malloc.h>
#endif

namespace foresight {
namespace {

TEST(AllocatorTest, FreedSampleBuffersStayInTheProcess) {
#if defined(FORESIGHT_TEST_ASAN) || !defined(M_TRIM_THRESHOLD)
  GTEST_SKIP() << "glibc's allocator is not the one in use";
#else
  ConfigureAllocatorForBatchWork();
  // 1000 samples of 192 x 50 doubles, what SampleFeatures returns for one P1 window.
  constexpr std::size_t kBlock = 192 * 50 * sizeof(double), kCount = 1000;
  std::vector<void*> blocks;
  for (std::size_t i = 0; i < kCount; ++i) {
    blocks.push_back(std::malloc(kBlock));
    ASSERT_NE(blocks.back(), nullptr);
    static_cast<volatile char*>(blocks.back())[0] = 1;
  }
  for (void* p : blocks) std::free(p);
  // Without the configuration glibc trims the heap top once 128 KB are free: nearly nothing
  // would be left in the free lists.
  const struct mallinfo2 info = mallinfo2();
  EXPECT_GE(info.fordblks, kBlock * kCount * 9 / 10);
#endif
}

}  // namespace
}  // namespace foresight
