// Tests predictor/src/motion/motion_io.cc: the archive reader, each bad-input case (one broken
// file each in tests/testdata), .txt and .txt.gz giving identical values, and the data root.
#include "foresight/predictor/motion_io.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <cstdlib>
#include <random>

#include "common/test_util.h"
#include "foresight/predictor/error.h"
#include "foresight/predictor/file_util.h"

namespace foresight {
namespace {

using ::testing::AllOf;
using testing::CompareMatrices;
using testing::DataRoot;
using ::testing::HasSubstr;
using testing::ScratchDir;
using ::testing::StartsWith;
using testing::TestDataDir;
using ::testing::ThrowsMessage;

std::string Path(const char* name) { return (TestDataDir() / name).string(); }

// The message of the InputError that reading the file throws ("" if none).
std::string ReadError(const std::filesystem::path& path) {
  try {
    ReadArchiveFile(path);
  } catch (const InputError& e) {
    return e.what();
  }
  return "";
}

TEST(MotionIoTest, ReadsGoodFile) {
  const Eigen::MatrixXd v = ReadArchiveFile(TestDataDir() / "good.txt");
  ASSERT_EQ(v.rows(), 99);
  ASSERT_EQ(v.cols(), 4);
  // Spot checks against the text itself, parsed with strtod.
  const std::string text = ReadFile(TestDataDir() / "good.txt");
  const char* p = text.c_str();
  for (int t = 0; t < 4; ++t) {
    for (int k = 0; k < 99; ++k) {
      char* end = nullptr;
      const double expected = std::strtod(p, &end);
      ASSERT_EQ(v(k, t), expected) << t << "," << k;
      p = end + 1;
    }
  }
}

TEST(MotionIoTest, GzipAndTextGiveIdenticalValues) {
  const Eigen::MatrixXd a = ReadArchiveFile(TestDataDir() / "good.txt");
  const Eigen::MatrixXd b = ReadArchiveFile(TestDataDir() / "good.txt.gz");
  EXPECT_TRUE(CompareMatrices(a, b, 0.0));
}

TEST(MotionIoTest, GzipAndTextIdenticalOnRealFileAndMatchStrtod) {
  // S1/walking_1 decompressed into scratch (the archive is never copied into the repo).
  const auto gz = DataRoot() / "dataset" / "S1" / "walking_1.txt.gz";
  const Eigen::MatrixXd from_gz = ReadArchiveFile(gz);
  ASSERT_EQ(from_gz.rows(), 99);
  EXPECT_EQ(from_gz.cols(), 3476);  // 3476 lines in this file
  const auto txt = ScratchDir() / "walking_1.txt";
  const std::string cmd = "gzip -dc '" + gz.string() + "' > '" + txt.string() + "'";
  ASSERT_EQ(std::system(cmd.c_str()), 0);
  const Eigen::MatrixXd from_txt = ReadArchiveFile(txt);
  EXPECT_TRUE(CompareMatrices(from_txt, from_gz, 0.0));
  // Every value of the first 200 lines equals strtod's correctly rounded result.
  const std::string text = ReadFile(txt);
  const char* p = text.c_str();
  for (int t = 0; t < 200; ++t) {
    for (int k = 0; k < 99; ++k) {
      char* end = nullptr;
      const double expected = std::strtod(p, &end);
      ASSERT_EQ(from_txt(k, t), expected) << t << "," << k;
      p = end + 1;
    }
  }
  // Row 0 of the archive is all zeros in the translation (evaluation.md 1).
  EXPECT_EQ(from_gz.col(0).head<3>().norm(), 0.0);
}

TEST(MotionIoTest, ParserMatchesStrtodOnAwkwardNumbers) {
  // Exponents, long mantissas, leading '+', integers, negative zero: the slow path and the fast
  // path both give strtod's double.
  std::mt19937 gen(5);
  std::uniform_real_distribution<double> u(-1e3, 1e3);
  std::vector<std::string> tokens = {"0",
                                     "-0",
                                     "+1.5",
                                     "1e-3",
                                     "-2.5E+2",
                                     "12345678901234567890",
                                     "0.12345678901234567890123",
                                     "9007199254740993",
                                     "1.",
                                     ".5",
                                     "-.25",
                                     "3.14159265358979323846",
                                     "1e-320"};
  char buf[64];
  while (tokens.size() < 99) {
    std::snprintf(buf, sizeof buf, tokens.size() % 2 ? "%.17g" : "%.9f", u(gen));
    tokens.emplace_back(buf);
  }
  std::string line;
  for (size_t i = 0; i < tokens.size(); ++i) line += (i ? "," : "") + tokens[i];
  const Eigen::MatrixXd v = ParseArchiveText(line + "\n", "awkward.txt");
  for (int k = 0; k < 99; ++k) {
    EXPECT_EQ(v(k, 0), std::strtod(tokens[k].c_str(), nullptr)) << tokens[k];
  }
  EXPECT_TRUE(std::signbit(v(1, 0)));
  // CRLF line ends are accepted.
  EXPECT_TRUE(CompareMatrices(ParseArchiveText(line + "\r\n" + line + "\r\n", "crlf.txt"),
                              v.replicate(1, 2), 0.0));
}

TEST(MotionIoTest, WrongValueCount) {
  EXPECT_THAT(ReadError(Path("wrong_count.txt")),
              AllOf(StartsWith(Path("wrong_count.txt") + ":2: "),
                    HasSubstr("expected 99 values, found 98")));
  EXPECT_THAT(ReadError(Path("too_many_values.txt")),
              AllOf(StartsWith(Path("too_many_values.txt") + ":3: "),
                    HasSubstr("expected 99 values, found 100")));
}

TEST(MotionIoTest, NotANumber) {
  EXPECT_THAT(ReadError(Path("not_a_number.txt")),
              AllOf(StartsWith(Path("not_a_number.txt") + ":2: "),
                    HasSubstr("value 7: expected a number, found '0.12x4'")));
  EXPECT_THAT([] { ParseArchiveText("1,2,,4\n", "x.txt"); },
              ThrowsMessage<InputError>(StartsWith("x.txt:1: value 3: expected a number")));
  EXPECT_THAT([] { ParseArchiveText(" 1,2\n", "x.txt"); },
              ThrowsMessage<InputError>(StartsWith("x.txt:1: value 1: expected a number")));
}

TEST(MotionIoTest, NanAndInf) {
  EXPECT_THAT(ReadError(Path("nan.txt")),
              AllOf(StartsWith(Path("nan.txt") + ":3: "),
                    HasSubstr("value 11: expected a finite number, found 'nan'")));
  EXPECT_THAT(ReadError(Path("inf.txt")),
              AllOf(StartsWith(Path("inf.txt") + ":1: "),
                    HasSubstr("value 99: expected a finite number, found '-inf'")));
  EXPECT_THAT([] { ParseArchiveText("1e999\n", "x.txt"); },
              ThrowsMessage<InputError>(HasSubstr("x.txt:1: value 1: expected a number in the "
                                                  "range of a double, found '1e999'")));
}

TEST(MotionIoTest, EmptyFileAndEmptyLine) {
  EXPECT_EQ(ReadError(Path("empty.txt")),
            Path("empty.txt") + ": empty file: expected lines of 99 comma-separated values");
  EXPECT_THAT(ReadError(Path("empty_line.txt")),
              StartsWith(Path("empty_line.txt") + ":2: expected 99 comma-separated values, "
                                                  "found an empty line"));
  // An empty gzip member is an empty file too.
  const auto dir = ScratchDir();
  const std::string cmd = "printf '' | gzip -c > '" + (dir / "empty.txt.gz").string() + "'";
  ASSERT_EQ(std::system(cmd.c_str()), 0);
  EXPECT_THAT(ReadError(dir / "empty.txt.gz"), HasSubstr("empty.txt.gz: empty file"));
}

TEST(MotionIoTest, ManyShortLinesFailFastAtTheFirstBadOne) {
  // 10^7 newlines would be 7.9 GB of values if allocated up front; the error comes first.
  const std::string newlines(10'000'000, '\n');
  EXPECT_THAT([&] { ParseArchiveText(newlines, "nl.txt"); },
              ThrowsMessage<InputError>(StartsWith("nl.txt:1: expected 99 comma-separated")));
  std::string text = ReadFile(TestDataDir() / "good.txt");
  for (int i = 0; i < 100000; ++i) text += "1,2\n";
  EXPECT_THAT([&] { ParseArchiveText(text, "short.txt"); },
              ThrowsMessage<InputError>(StartsWith("short.txt:5: expected 99 values, found 2")));
}

TEST(MotionIoTest, TruncatedText) {
  EXPECT_THAT(ReadError(Path("truncated.txt")),
              AllOf(StartsWith(Path("truncated.txt") + ":3: expected 99 values, found "),
                    HasSubstr("truncated")));
  // Cut inside the last number: still 99 values, but no line end.
  EXPECT_THAT(ReadError(Path("truncated_last_number.txt")),
              StartsWith(Path("truncated_last_number.txt") +
                         ":2: the last line has no line end (truncated file?)"));
}

TEST(MotionIoTest, TruncatedAndCorruptGzip) {
  EXPECT_THAT(ReadError(Path("truncated.txt.gz")),
              StartsWith(Path("truncated.txt.gz") + ": truncated gzip file"));
  EXPECT_THAT(ReadError(Path("corrupt.txt.gz")),
              StartsWith(Path("corrupt.txt.gz") + ": corrupt gzip data: "));
  // Errors inside a good gzip stream name the .gz file and the line of the text.
  EXPECT_THAT(ReadError(Path("wrong_count.txt.gz")),
              StartsWith(Path("wrong_count.txt.gz") + ":2: expected 99 values, found 98"));
  // Garbage after the stream is not ignored.
  const auto dir = ScratchDir();
  WriteFileAtomically(dir / "trailing.txt.gz", ReadFile(Path("good.txt.gz")) + "junk");
  EXPECT_THAT(ReadError(dir / "trailing.txt.gz"),
              HasSubstr("unexpected data after the end of the gzip stream"));
  // Two members (cat a.gz b.gz) are one file.
  WriteFileAtomically(dir / "two.txt.gz",
                      ReadFile(Path("good.txt.gz")) + ReadFile(Path("good.txt.gz")));
  EXPECT_EQ(ReadArchiveFile(dir / "two.txt.gz").cols(), 8);
  // A CRC error (last 8 bytes are CRC32 and ISIZE) is caught.
  std::string bad_crc = ReadFile(Path("good.txt.gz"));
  bad_crc[bad_crc.size() - 8] ^= 0x01;
  WriteFileAtomically(dir / "crc.txt.gz", bad_crc);
  EXPECT_THAT(ReadError(dir / "crc.txt.gz"), HasSubstr("corrupt gzip data: incorrect data check"));
}

TEST(MotionIoTest, MissingFileFolderAndRoot) {
  EXPECT_EQ(ReadError(TestDataDir() / "no_such_file.txt"),
            Path("no_such_file.txt") + ": no such file");
  const auto root = ScratchDir();
  EXPECT_THAT(
      [&] {
        ReadMotion(root, {"S1", "walking", 1});
      },
      ThrowsMessage<InputError>(HasSubstr("no dataset/ folder")));
  std::filesystem::create_directories(root / "dataset");
  EXPECT_THAT(
      [&] {
        ReadMotion(root, {"S1", "walking", 1});
      },
      ThrowsMessage<InputError>(
          AllOf(StartsWith((root / "dataset" / "S1").string()), HasSubstr("no such folder"))));
  WriteFileAtomically(root / "dataset" / "S1" / "eating_1.txt", ReadFile(Path("good.txt")));
  EXPECT_THAT(
      [&] {
        ReadMotion(root, {"S1", "walking", 2});
      },
      ThrowsMessage<InputError>(
          AllOf(StartsWith((root / "dataset" / "S1" / "walking_2.txt").string()),
                HasSubstr("neither walking_2.txt nor walking_2.txt.gz exists"))));
  const Motion m = ReadMotion(root, {"S1", "eating", 1});
  EXPECT_EQ(m.num_frames(), 4);
  EXPECT_EQ(m.fps, 50.0);
  EXPECT_EQ(m.id.ToString(), "S1/eating_1");
  // .txt is preferred over .txt.gz when both exist.
  WriteFileAtomically(root / "dataset" / "S1" / "eating_1.txt.gz",
                      ReadFile(Path("corrupt.txt.gz")));
  EXPECT_EQ(FindSequenceFile(root, {"S1", "eating", 1}), root / "dataset" / "S1" / "eating_1.txt");
  EXPECT_EQ(FindSequenceFile(root, {"S1", "eating", 2}), std::nullopt);
}

TEST(MotionIoTest, ResolveDataRoot) {
  const auto root = ScratchDir();
  EXPECT_THAT([&] { ResolveDataRoot((root / "nope").string()); },
              ThrowsMessage<InputError>(
                  AllOf(StartsWith((root / "nope").string()), HasSubstr("from --data"))));
  EXPECT_THAT([&] { ResolveDataRoot(root.string()); },
              ThrowsMessage<InputError>(HasSubstr("no dataset/ folder")));
  std::filesystem::create_directories(root / "dataset");
  EXPECT_EQ(ResolveDataRoot(root.string()), root);
  // The flag wins over $H36M_DIR; without the flag the variable is used.
  ::setenv("H36M_DIR", "/nonexistent/h36m", 1);
  EXPECT_EQ(ResolveDataRoot(root.string()), root);
  EXPECT_THAT(
      [] { ResolveDataRoot(); },
      ThrowsMessage<InputError>(AllOf(StartsWith("/nonexistent/h36m"), HasSubstr("$H36M_DIR"))));
  ::unsetenv("H36M_DIR");
}

TEST(MotionIoTest, SubjectsAndActions) {
  EXPECT_EQ(ArchiveSubjects().size(), 7u);
  EXPECT_EQ(ArchiveActions().size(), 15u);
  EXPECT_TRUE(std::is_sorted(ArchiveActions().begin(), ArchiveActions().end()));
}

}  // namespace
}  // namespace foresight
