// Tests predictor/src/gp/gp_model_file.cc: round trip (bit-identical parameters and forecasts)
// and each corruption case (truncated, wrong version, wrong checksum, wrong sizes).
#include "foresight/predictor/gp_model_file.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <zlib.h>

#include <cstdio>
#include <random>
#include <string>

#include "common/test_util.h"
#include "foresight/predictor/error.h"
#include "foresight/predictor/file_util.h"

namespace foresight {
namespace {

using ::testing::HasSubstr;

GpModelFile MakeModel() {
  GpConfig config;
  config.input_size = 4;
  config.output_size = 6;
  config.num_latents = 2;
  config.num_inducing = 5;
  config.kernel = GpKernel::kMatern52;
  config.jitter_u = 1e-5;
  GpModelFile model;
  model.params = GpParameters(config, 3);
  std::mt19937_64 rng(4);
  std::normal_distribution<double> n01;
  for (auto& x : model.params.data()) x = 0.3 * n01(rng);
  for (int g = 0; g < 3; ++g) {
    for (int l = 0; l < 2; ++l) {
      auto C = model.params.view(g).C(l);
      C.triangularView<Eigen::StrictlyUpper>().setZero();
      C.diagonal().array() += 1.0;
    }
  }
  model.meta["representation"] = "6d";
  model.meta["note"] = "two words\nand a newline";
  model.arrays["norm_mean"] = {1.5, -2.25, 3.0};
  model.arrays["empty"] = {};
  return model;
}

// Replaces the trailing checksum so that only the intended defect remains.
std::string Reseal(std::string bytes) {
  bytes.resize(bytes.size() - 15);
  char crc[32];
  std::snprintf(
      crc, sizeof(crc), "crc32 %08lx\n",
      crc32(0L, reinterpret_cast<const Bytef*>(bytes.data()), static_cast<uInt>(bytes.size())));
  return bytes + crc;
}

TEST(GpModelFile, RoundTripIsBitIdentical) {
  const GpModelFile model = MakeModel();
  const auto path = testing::ScratchDir() / "model.fgp";
  WriteGpModelFile(path, model);
  const GpModelFile back = ReadGpModelFile(path);
  EXPECT_TRUE((back.params.data().array() == model.params.data().array()).all());
  EXPECT_EQ(back.params.config().kernel, GpKernel::kMatern52);
  EXPECT_EQ(back.params.config().jitter_u, 1e-5);
  EXPECT_EQ(back.meta, model.meta);
  EXPECT_EQ(back.arrays, model.arrays);
  const GpPredictor a(model.params), b(back.params);
  GpPrediction pa(model.params.config()), pb(back.params.config());
  const Eigen::VectorXd x = Eigen::VectorXd::LinSpaced(4, -1, 1);
  for (int g = 0; g < 3; ++g) {
    a.Predict(g, x, &pa);
    b.Predict(g, x, &pb);
    EXPECT_TRUE((pa.mean.array() == pb.mean.array()).all());
    EXPECT_TRUE((pa.psi.array() == pb.psi.array()).all());
    EXPECT_TRUE((pa.noise_var.array() == pb.noise_var.array()).all());
  }
}

TEST(GpModelFile, CorruptionsGiveClearErrors) {
  const std::string good = SerializeGpModel(MakeModel());
  const std::filesystem::path path = "m.fgp";
  auto error_of = [&](const std::string& bytes) {
    try {
      ParseGpModel(bytes, path);
    } catch (const InputError& e) {
      return std::string(e.what());
    }
    return std::string("no error");
  };
  EXPECT_EQ(error_of(good), "no error");
  EXPECT_THAT(error_of(good.substr(0, good.size() / 2)), HasSubstr("m.fgp: truncated"));
  EXPECT_THAT(error_of(good.substr(0, good.size() - 1)), HasSubstr("truncated"));
  // Truncated but resealed: the structure itself is short.
  EXPECT_THAT(error_of(Reseal(good.substr(0, good.size() - 15 - 100) + std::string(15, ' '))),
              HasSubstr("truncated or malformed"));
  std::string version = good;
  version.replace(version.find("version 1"), 9, "version 2");
  EXPECT_THAT(error_of(version), HasSubstr("format version 2, expected 1"));
  std::string flipped = good;
  flipped[good.size() - 40] ^= 0x01;  // inside the parameters
  EXPECT_THAT(error_of(flipped), HasSubstr("checksum mismatch"));
  std::string sizes = good;
  sizes.replace(sizes.find("config num_inducing 5"), 21, "config num_inducing 6");
  EXPECT_THAT(error_of(Reseal(sizes)), HasSubstr("doubles per group, the config needs"));
  EXPECT_THAT(error_of("hello\n"), HasSubstr("not a Foresight GP model file"));
  try {
    ReadGpModelFile(testing::ScratchDir() / "missing.fgp");
    ADD_FAILURE() << "no error";
  } catch (const InputError& e) {
    EXPECT_THAT(e.what(), HasSubstr("missing.fgp"));
  }
}

}  // namespace
}  // namespace foresight
