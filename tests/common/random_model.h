// A small but real predictor model for tests: the 6D normalisation of S1 walking_1 and random GP
// parameters of the right shapes (training is tested elsewhere; these pin the plumbing).
#pragma once

#include <cstdint>

#include "foresight/predictor/model_file.h"

namespace foresight::testing {

/// 96 groups, H past and F future frames, M = 8 inducing points, parameters drawn from seed.
PredictorModel MakeRandomModel(int num_input_frames = 12, int num_output_frames = 50,
                               std::uint64_t seed = 7);

}  // namespace foresight::testing
