// New recordings from an archive clip, for scenario variation (issue 11): the same person
// replayed faster or slower, or mirrored left to right. Both act on the archive values (99 x T),
// so everything downstream (the replay, the predictor's input windows, the oracle) sees one
// consistent clip.
#pragma once

#include "foresight/predictor/motion_io.h"

namespace foresight {

/// The clip replayed at `speed` times its pace, resampled at the archive's rate: frame i is the
/// original at time i * speed (in frames), floor((T - 1) / speed) + 1 frames. Between two
/// archive frames the root position is interpolated linearly and every rotation by slerp, so the
/// joint positions follow the recording's path at warped times; a frame falling on an archive
/// frame is copied exactly. @throws std::invalid_argument unless speed is in [0.25, 4]
Motion WarpMotion(const Motion& motion, double speed);
/// The number of frames WarpMotion gives a clip of num_frames frames (num_frames at speed 1).
int WarpedFrameCount(int num_frames, double speed);

/// The clip mirrored in the skeleton's sagittal plane (x = 0 of the archive's root frame, where
/// the left and right hips sit at x = +-0.133 m): left and right joints swap, every rotation R
/// becomes M R M with M = diag(-1, 1, 1) (its expmap (rx, ry, rz) becomes (rx, -ry, -rz)), the
/// root position's x changes sign. The joint positions are then M times those of the original's
/// mirror joints, up to the skeleton's slight left/right offset differences (the wrist ends).
Motion MirrorMotion(const Motion& motion);

}  // namespace foresight
