// A GoogleTest fixture for simulation tests that fails on any MuJoCo warning (style.md 2.8), as
// MuJoCo's own test/fixture.h does.
#pragma once

#include <gtest/gtest.h>

#include "foresight/sim/scene.h"

namespace foresight::sim::testing {

class MujocoTest : public ::testing::Test {
 protected:
  void SetUp() override {
    InstallMujocoHandlers();
    ResetMujocoWarningMessages();
  }
  void TearDown() override {
    EXPECT_EQ(MujocoWarningMessageCount(), 0)
        << "last MuJoCo warning: " << LastMujocoWarningMessage();
  }
  /// Fails the test if d has counted any warning.
  static void ExpectNoDataWarnings(const mjData* d) {
    for (int i = 0; i < mjNWARNING; ++i) {
      EXPECT_EQ(d->warning[i].number, 0) << "mjData warning kind " << i;
    }
  }
};

}  // namespace foresight::sim::testing
