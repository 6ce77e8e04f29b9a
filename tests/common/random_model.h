// A small but real predictor model for tests: the 6D normalisation of S1 walking_1 and random GP
// parameters of the right shapes (training is tested elsewhere; these pin the plumbing).
#pragma once

#include <cstdint>

#include "foresight/predictor/model_file.h"

namespace foresight::testing {

/// Random GP parameters of params' shapes: Z ~ N(0, 1), W ~ N(0, 0.25), m ~ N(0, 1), small noise
/// (with a noise rank, U ~ N(0, 0.15²)), C = 0.3 I (what MakeRandomModel uses; the root model of
/// a test too).
void RandomizeGpParameters(std::uint64_t seed, GpParameters* params);

/// 96 groups, H past and F future frames, M = 8 inducing points, parameters drawn from seed.
PredictorModel MakeRandomModel(int num_input_frames = 12, int num_output_frames = 50,
                               std::uint64_t seed = 7, int noise_rank = 0);

}  // namespace foresight::testing
