// Tests predictor/src/motion/error.cc and file_util.cc: error messages carry the place, and files
// are written atomically.
#include "foresight/predictor/error.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <filesystem>

#include "common/test_util.h"
#include "foresight/predictor/file_util.h"

namespace foresight {
namespace {

using ::testing::HasSubstr;
using ::testing::StartsWith;

TEST(InputErrorTest, MessageStartsWithPathAndLine) {
  const InputError e("S1/walking_1.txt", 12, "expected 99 values, found 98");
  EXPECT_STREQ(e.what(), "S1/walking_1.txt:12: expected 99 values, found 98");
  EXPECT_EQ(e.line(), 12);
  EXPECT_EQ(e.problem(), "expected 99 values, found 98");
}

TEST(InputErrorTest, LineZeroMeansWholeFile) {
  const InputError e("model.fsm", 0, "bad checksum");
  EXPECT_STREQ(e.what(), "model.fsm: bad checksum");
}

TEST(ThrowUnlessTest, NamesConditionAndDetail) {
  auto f = [](int n) { FORESIGHT_THROW_UNLESS(n > 0, "n = " + std::to_string(n)); };
  EXPECT_NO_THROW(f(1));
  try {
    f(-3);
    FAIL() << "no throw";
  } catch (const std::invalid_argument& e) {
    EXPECT_THAT(e.what(), HasSubstr("'n > 0'"));
    EXPECT_THAT(e.what(), HasSubstr("n = -3"));
    EXPECT_THAT(e.what(), HasSubstr("error_test.cc"));
  }
}

TEST(FileUtilTest, AtomicWriteRoundTripAndNoTempLeft) {
  const auto dir = testing::ScratchDir();
  const auto path = dir / "sub" / "out.txt";
  WriteFileAtomically(path, "first");
  WriteFileAtomically(path, "second\n");
  EXPECT_EQ(ReadFile(path), "second\n");
  int entries = 0;
  for (const auto& e : std::filesystem::directory_iterator(path.parent_path())) {
    (void)e;
    ++entries;
  }
  EXPECT_EQ(entries, 1);
}

TEST(FileUtilTest, ReadMissingFileNamesIt) {
  EXPECT_THAT([] { ReadFile("/nonexistent/x.txt"); },
              ::testing::ThrowsMessage<InputError>(StartsWith("/nonexistent/x.txt: ")));
}

}  // namespace
}  // namespace foresight
