// Headless rendering of the work cell (safety.md 8.5): an OSMesa context made current before
// mjr_makeContext, MuJoCo's offscreen framebuffer, a named camera, shadows off by default, a
// text overlay, and RGB frames read back top row first.
//
//   OffscreenRenderer renderer(scene.model(), RenderOptions{});
//   renderer.Render(scene.model(), scene.mutable_data(), {{"d", "0.42 m"}}, &rgb);
#pragma once

#include <mujoco/mujoco.h>

#include <array>
#include <functional>
#include <memory>
#include <span>
#include <string>
#include <utility>
#include <vector>

#include "foresight/sim/separation.h"

namespace foresight::sim {

struct RenderOptions {
  int width = 640;                  ///< [px], <= the model's offwidth
  int height = 480;                 ///< [px], <= the model's offheight
  std::string camera = "overview";  ///< a named camera of the model
  bool shadows = false;             ///< scn.flags[mjRND_SHADOW]; costly on llvmpipe
  int max_geoms = 4000;             ///< mjvScene capacity: model geoms plus drawn regions
  bool IsValid(std::string* error) const;
};

/// One text overlay line: label (left column) and value (right column).
using OverlayLine = std::pair<std::string, std::string>;

/// Owns the OSMesa context, the mjvScene and the mjrContext. Not copyable; one per thread.
class OffscreenRenderer {
 public:
  /// @throws std::invalid_argument if options are invalid, the camera is unknown or the size
  ///   exceeds the model's offscreen buffer
  /// @throws std::runtime_error if OSMesa or the offscreen framebuffer cannot be created
  OffscreenRenderer(const mjModel* m, const RenderOptions& options);
  ~OffscreenRenderer();
  OffscreenRenderer(const OffscreenRenderer&) = delete;
  OffscreenRenderer& operator=(const OffscreenRenderer&) = delete;

  /// Hook called after mjv_updateScene to append decorative geoms (e.g. predicted regions,
  /// safety.md 8.4); it must keep scn->ngeom < scn->maxgeom.
  void set_decorator(std::function<void(mjvScene*)> decorator) {
    decorator_ = std::move(decorator);
  }

  /// Renders d from the camera and returns width x height x 3 bytes (RGB, top row first).
  /// @param[in] overlay lines drawn top-left (empty: none)
  void Render(const mjModel* m, mjData* d, const std::vector<OverlayLine>& overlay,
              std::vector<unsigned char>* rgb);

  int width() const { return options_.width; }
  int height() const { return options_.height; }

 private:
  struct Impl;
  RenderOptions options_;
  std::unique_ptr<Impl> impl_;
  std::function<void(mjvScene*)> decorator_;
};

/// Appends capsules (in W) to scn as decorative geoms (safety.md 8.4: mjv_initGeom, then
/// mjv_makeConnector; objtype mjOBJ_UNKNOWN, objid -1, category mjCAT_DECOR, segid -1). A capsule
/// whose segment is shorter than 1e-9 m is drawn as a sphere; a tapered one (separation.h) as
/// its plain capsule of the larger radius, which contains it (drawn in pieces, their overlaps
/// stacked the translucency and used up the scene's geoms). An rgba alpha below 0.995 draws it
/// translucent. A capsule that contains the camera (scn->camera after mjv_updateScene) is
/// skipped: from inside it would only tint the whole picture. Stops when scn->ngeom reaches
/// scn->maxgeom.
/// @returns the number of geoms added
int AddCapsuleGeoms(mjvScene* scn, std::span<const Capsule> capsules,
                    const std::array<float, 4>& rgba);

}  // namespace foresight::sim
