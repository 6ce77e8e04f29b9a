// Tests src/sim/render.cc and video.cc: offscreen frames have the right size and show the scene
// (not blank), the overlay draws, and ffmpeg turns frames into an MP4 that ffprobe can count.
#include "foresight/sim/render.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <array>
#include <cstdio>
#include <fstream>
#include <set>

#include "common/test_util.h"
#include "foresight/sim/scene.h"
#include "foresight/sim/video.h"
#include "mujoco_fixture.h"

namespace foresight::sim {
namespace {

class RenderTest : public testing::MujocoTest {};

/// Render options of a small frame from the overview camera.
RenderOptions SmallFrame(int width, int height) {
  RenderOptions options;
  options.width = width;
  options.height = height;
  return options;
}

/// Number of distinct colours in an RGB image.
int CountColours(const std::vector<unsigned char>& rgb) {
  std::set<int> colours;
  for (size_t i = 0; i + 2 < rgb.size(); i += 3) {
    colours.insert(rgb[i] << 16 | rgb[i + 1] << 8 | rgb[i + 2]);
  }
  return static_cast<int>(colours.size());
}

TEST_F(RenderTest, FrameHasTheRequestedSizeAndIsNotBlank) {
  Scene scene;
  OffscreenRenderer renderer(scene.model(), SmallFrame(160, 120));
  std::vector<unsigned char> rgb;
  renderer.Render(scene.model(), scene.mutable_data(), {}, &rgb);
  ASSERT_EQ(rgb.size(), 160u * 120u * 3u);
  EXPECT_GT(CountColours(rgb), 50);  // floor checker, table, robot, person, shading
  // The overlay changes the top-left corner and nothing at the bottom right.
  std::vector<unsigned char> with_text;
  renderer.Render(scene.model(), scene.mutable_data(), {{"d", "0.123 m"}, {"alpha", "1.00"}},
                  &with_text);
  ASSERT_EQ(with_text.size(), rgb.size());
  int changed_top_left = 0;
  for (int y = 0; y < 30; ++y) {
    for (int x = 0; x < 80; ++x) {
      const size_t i = (static_cast<size_t>(y) * 160 + x) * 3;
      changed_top_left += rgb[i] != with_text[i] || rgb[i + 1] != with_text[i + 1];
    }
  }
  EXPECT_GT(changed_top_left, 20);
  const size_t last = rgb.size() - 3;
  EXPECT_EQ(rgb[last], with_text[last]);
}

TEST_F(RenderTest, CapsuleGeomsAreDecorAndStayBelowMaxgeom) {
  Scene scene;
  mjvScene scn;
  mjv_defaultScene(&scn);
  mjv_makeScene(scene.model(), &scn, 3);
  scn.ngeom = 0;
  scn.camera[0].pos[0] = scn.camera[1].pos[0] = 10.0f;  // the eye at (10, 0, 0)
  scn.camera[0].pos[1] = scn.camera[1].pos[1] = 0.0f;
  scn.camera[0].pos[2] = scn.camera[1].pos[2] = 0.0f;
  const std::vector<Capsule> capsules = {
      {{0, 0, 0}, {0, 0, 1}, 0.2},   // capsule
      {{1, 1, 1}, {1, 1, 1}, 0.3},   // sphere
      {{9, 0, 0}, {9, 0, 1}, 1.5},   // contains the eye: skipped
      {{2, 0, 0}, {2, 0, 1}, 0.1},   // the third geom: fills the scene
      {{3, 0, 0}, {3, 0, 1}, 0.1}};  // no room left
  const std::array<float, 4> rgba = {0.1f, 0.2f, 0.3f, 0.25f};
  EXPECT_EQ(AddCapsuleGeoms(&scn, capsules, rgba), 3);
  ASSERT_EQ(scn.ngeom, 3);
  const mjvGeom& capsule = scn.geoms[0];
  EXPECT_EQ(capsule.type, mjGEOM_CAPSULE);
  EXPECT_NEAR(capsule.size[0], 0.2, 1e-6);
  EXPECT_NEAR(capsule.size[2], 0.5, 1e-6);  // mjv_makeConnector: half length in size[2]
  EXPECT_NEAR(capsule.pos[2], 0.5, 1e-6);
  const mjvGeom& sphere = scn.geoms[1];
  EXPECT_EQ(sphere.type, mjGEOM_SPHERE);
  EXPECT_NEAR(sphere.size[0], 0.3, 1e-6);
  EXPECT_NEAR(sphere.pos[0], 1.0, 1e-6);
  EXPECT_NEAR(scn.geoms[2].pos[0], 2.0, 1e-6);
  for (int i = 0; i < 3; ++i) {
    EXPECT_EQ(scn.geoms[i].objtype, mjOBJ_UNKNOWN);
    EXPECT_EQ(scn.geoms[i].objid, -1);
    EXPECT_EQ(scn.geoms[i].category, mjCAT_DECOR);
    EXPECT_EQ(scn.geoms[i].segid, -1);
    EXPECT_EQ(scn.geoms[i].rgba[3], 0.25f);
  }
  EXPECT_EQ(AddCapsuleGeoms(&scn, capsules, rgba), 0);
  mjv_freeScene(&scn);
}

TEST_F(RenderTest, DecoratorRegionsShowInTheFrame) {
  Scene scene;
  OffscreenRenderer renderer(scene.model(), SmallFrame(160, 120));
  std::vector<unsigned char> plain, decorated;
  renderer.Render(scene.model(), scene.mutable_data(), {}, &plain);
  // A translucent green sphere on the table top in front of the overview camera.
  renderer.set_decorator([](mjvScene* scn) {
    const std::vector<Capsule> region = {{{0.5, 0, 0.9}, {0.5, 0, 0.9}, 0.3}};
    AddCapsuleGeoms(scn, region, {0.1f, 0.9f, 0.1f, 0.25f});
  });
  renderer.Render(scene.model(), scene.mutable_data(), {}, &decorated);
  int greener = 0;
  for (size_t i = 0; i + 2 < plain.size(); i += 3) {
    greener += decorated[i + 1] > plain[i + 1] + 10 && decorated[i] < plain[i] + 5;
  }
  EXPECT_GT(greener, 100);
}

TEST_F(RenderTest, RowsAreTopFirst) {
  // From the overview camera the floor fills the bottom of the image and the sky (MuJoCo's
  // black background) the top: the top row is darker than the bottom row.
  Scene scene;
  OffscreenRenderer renderer(scene.model(), SmallFrame(64, 48));
  std::vector<unsigned char> rgb;
  renderer.Render(scene.model(), scene.mutable_data(), {}, &rgb);
  auto row_sum = [&](int y) {
    long sum = 0;
    for (int i = 0; i < 64 * 3; ++i) sum += rgb[static_cast<size_t>(y) * 64 * 3 + i];
    return sum;
  };
  EXPECT_LT(row_sum(0), row_sum(47));
}

TEST_F(RenderTest, UnknownCameraAndOversizeAreRejected) {
  Scene scene;
  RenderOptions options;
  options.camera = "nope";
  EXPECT_THROW(OffscreenRenderer(scene.model(), options), std::invalid_argument);
  options.camera = "side";
  options.width = 1280;  // the model's offscreen buffer is 640 x 480
  EXPECT_THROW(OffscreenRenderer(scene.model(), options), std::invalid_argument);
}

/// Frames counted by ffprobe (decoding every frame), or -1.
int FfprobeFrameCount(const std::filesystem::path& path) {
  const std::string command =
      "ffprobe -v error -count_frames -select_streams v:0 -show_entries stream=nb_read_frames "
      "-of csv=p=0 '" +
      path.string() + "' 2>/dev/null";
  FILE* pipe = popen(command.c_str(), "r");
  if (pipe == nullptr) return -1;
  int frames = -1;
  if (std::fscanf(pipe, "%d", &frames) != 1) frames = -1;
  pclose(pipe);
  return frames;
}

TEST_F(RenderTest, VideoEncoderWritesAnMp4WithEveryFrame) {
  Scene scene;
  OffscreenRenderer renderer(scene.model(), SmallFrame(160, 120));
  const auto path = foresight::testing::ScratchDir() / "clip.mp4";
  VideoOptions video;
  video.width = 160;
  video.height = 120;
  std::string error;
  auto encoder = VideoEncoder::Start(path, video, &error);
  ASSERT_NE(encoder, nullptr) << error;
  std::vector<unsigned char> rgb;
  for (int i = 0; i < 12; ++i) {
    scene.mutable_data()->qpos[0] = 0.1 * i;  // the robot turns
    mj_forward(scene.model(), scene.mutable_data());
    renderer.Render(scene.model(), scene.mutable_data(), {{"frame", std::to_string(i)}}, &rgb);
    ASSERT_TRUE(encoder->WriteFrame(rgb.data(), &error)) << error;
  }
  EXPECT_FALSE(std::filesystem::exists(path));  // only the temporary file so far
  ASSERT_TRUE(encoder->Finish(&error)) << error;
  ASSERT_TRUE(std::filesystem::exists(path));
  EXPECT_EQ(FfprobeFrameCount(path), 12);
  // No temporary file is left behind.
  int files = 0;
  for (const auto& entry : std::filesystem::directory_iterator(path.parent_path())) {
    (void)entry;
    ++files;
  }
  EXPECT_EQ(files, 1);
}

TEST_F(RenderTest, MissingFfmpegIsAClearError) {
  VideoOptions video;
  video.ffmpeg = "ffmpeg-that-does-not-exist";
  std::string error;
  auto encoder = VideoEncoder::Start(foresight::testing::ScratchDir() / "x.mp4", video, &error);
  EXPECT_EQ(encoder, nullptr);
  EXPECT_THAT(error, ::testing::HasSubstr("ffmpeg-that-does-not-exist"));
  EXPECT_THAT(error, ::testing::HasSubstr("installed"));
}

TEST_F(RenderTest, OddVideoSizeIsRejected) {
  VideoOptions video;
  video.width = 161;
  std::string error;
  EXPECT_EQ(VideoEncoder::Start(foresight::testing::ScratchDir() / "x.mp4", video, &error),
            nullptr);
  EXPECT_THAT(error, ::testing::HasSubstr("even"));
}

}  // namespace
}  // namespace foresight::sim
