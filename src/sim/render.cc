// OSMesa + MuJoCo offscreen rendering (render.h).
#include "foresight/sim/render.h"

#include <GL/osmesa.h>

#include <Eigen/Core>
#include <cstring>
#include <stdexcept>

#include "foresight/predictor/error.h"

namespace foresight::sim {

struct OffscreenRenderer::Impl {
  OSMesaContext gl = nullptr;
  std::vector<unsigned char> gl_buffer;  ///< OSMesa's default framebuffer (unused by MuJoCo)
  mjvScene scn;
  mjvCamera cam;
  mjvOption opt;
  mjrContext con;
  bool scene_made = false;
  bool context_made = false;
  std::vector<unsigned char> flipped;
};

bool RenderOptions::IsValid(std::string* error) const {
  auto fail = [&](const std::string& message) {
    if (error != nullptr) *error = "RenderOptions::" + message;
    return false;
  };
  if (width < 16 || height < 16 || width > 4096 || height > 4096) {
    return fail("size " + std::to_string(width) + "x" + std::to_string(height) +
                " not in [16, 4096]");
  }
  if (camera.empty()) return fail("camera is empty");
  if (max_geoms < 100) return fail("max_geoms < 100");
  return true;
}

OffscreenRenderer::OffscreenRenderer(const mjModel* m, const RenderOptions& options)
    : options_(options), impl_(std::make_unique<Impl>()) {
  std::string error;
  FORESIGHT_THROW_UNLESS(options.IsValid(&error), error);
  FORESIGHT_THROW_UNLESS(m != nullptr);
  FORESIGHT_THROW_UNLESS(
      options.width <= m->vis.global.offwidth && options.height <= m->vis.global.offheight,
      "render size exceeds the model's <visual><global offwidth/offheight>");
  const int camera = mj_name2id(m, mjOBJ_CAMERA, options.camera.c_str());
  FORESIGHT_THROW_UNLESS(camera >= 0, "the model has no camera named '" + options.camera + "'");

  // The GL context must be current before mjr_makeContext (MuJoCo finds GL among the loaded
  // libraries).
  impl_->gl = OSMesaCreateContextExt(OSMESA_RGBA, 24, 8, 0, nullptr);
  if (impl_->gl == nullptr) throw std::runtime_error("OSMesaCreateContextExt failed");
  impl_->gl_buffer.resize(static_cast<size_t>(options.width) * options.height * 4);
  if (!OSMesaMakeCurrent(impl_->gl, impl_->gl_buffer.data(), GL_UNSIGNED_BYTE, options.width,
                         options.height)) {
    OSMesaDestroyContext(impl_->gl);
    throw std::runtime_error("OSMesaMakeCurrent failed");
  }
  mjv_defaultScene(&impl_->scn);
  mjv_defaultCamera(&impl_->cam);
  mjv_defaultOption(&impl_->opt);
  mjr_defaultContext(&impl_->con);
  mjv_makeScene(m, &impl_->scn, options.max_geoms);
  impl_->scene_made = true;
  // Text stays readable but small enough to leave the scene visible at any size.
  const int font_scale = options.height >= 720   ? mjFONTSCALE_200
                         : options.height >= 400 ? mjFONTSCALE_100
                                                 : mjFONTSCALE_50;
  mjr_makeContext(m, &impl_->con, font_scale);
  impl_->context_made = true;
  mjr_setBuffer(mjFB_OFFSCREEN, &impl_->con);
  if (impl_->con.currentBuffer != mjFB_OFFSCREEN) {
    throw std::runtime_error("MuJoCo offscreen framebuffer is not available (OSMesa)");
  }
  impl_->cam.type = mjCAMERA_FIXED;
  impl_->cam.fixedcamid = camera;
  impl_->scn.flags[mjRND_SHADOW] = options.shadows ? 1 : 0;
}

OffscreenRenderer::~OffscreenRenderer() {
  if (impl_ == nullptr) return;
  if (impl_->gl != nullptr) {
    OSMesaMakeCurrent(impl_->gl, impl_->gl_buffer.data(), GL_UNSIGNED_BYTE, options_.width,
                      options_.height);
  }
  if (impl_->context_made) mjr_freeContext(&impl_->con);
  if (impl_->scene_made) mjv_freeScene(&impl_->scn);
  if (impl_->gl != nullptr) OSMesaDestroyContext(impl_->gl);
}

void OffscreenRenderer::Render(const mjModel* m, mjData* d, const std::vector<OverlayLine>& overlay,
                               std::vector<unsigned char>* rgb) {
  FORESIGHT_THROW_UNLESS(rgb != nullptr);
  // Another renderer may have been made current in between (tests make several).
  OSMesaMakeCurrent(impl_->gl, impl_->gl_buffer.data(), GL_UNSIGNED_BYTE, options_.width,
                    options_.height);
  mjr_setBuffer(mjFB_OFFSCREEN, &impl_->con);
  const mjrRect viewport{0, 0, options_.width, options_.height};
  mjv_updateScene(m, d, &impl_->opt, nullptr, &impl_->cam, mjCAT_ALL, &impl_->scn);
  if (decorator_) decorator_(&impl_->scn);
  mjr_render(viewport, &impl_->scn, &impl_->con);
  if (!overlay.empty()) {
    std::string labels, values;
    for (const auto& [label, value] : overlay) {
      labels += (labels.empty() ? "" : "\n") + label;
      values += (values.empty() ? "" : "\n") + value;
    }
    mjr_overlay(mjFONT_NORMAL, mjGRID_TOPLEFT, viewport, labels.c_str(), values.c_str(),
                &impl_->con);
  }
  const size_t row = static_cast<size_t>(options_.width) * 3;
  impl_->flipped.resize(row * options_.height);
  mjr_readPixels(impl_->flipped.data(), nullptr, viewport, &impl_->con);
  // OpenGL returns the bottom row first; video wants the top row first.
  rgb->resize(row * options_.height);
  for (int y = 0; y < options_.height; ++y) {
    std::memcpy(rgb->data() + row * y, impl_->flipped.data() + row * (options_.height - 1 - y),
                row);
  }
}

int AddCapsuleGeoms(mjvScene* scn, std::span<const Capsule> capsules,
                    const std::array<float, 4>& rgba) {
  FORESIGHT_THROW_UNLESS(scn != nullptr);
  // The eye of the rendered view (mjv_updateScene sets both GL cameras; mono: equal).
  const Eigen::Vector3d eye(0.5 * (scn->camera[0].pos[0] + scn->camera[1].pos[0]),
                            0.5 * (scn->camera[0].pos[1] + scn->camera[1].pos[1]),
                            0.5 * (scn->camera[0].pos[2] + scn->camera[1].pos[2]));
  int added = 0;
  for (const Capsule& c : capsules) {
    if (scn->ngeom >= scn->maxgeom) break;
    // Seen from inside, a translucent capsule only tints the whole picture and hides the scene.
    if (CalcSegmentClosestPoints(c.p0, c.p1, eye, eye).distance <= c.radius) continue;
    mjvGeom* g = scn->geoms + scn->ngeom;
    const bool sphere = (c.p1 - c.p0).norm() < 1e-9;
    const mjtNum size[3] = {c.radius, c.radius, c.radius};
    const mjtNum pos[3] = {c.p0.x(), c.p0.y(), c.p0.z()};
    mjv_initGeom(g, sphere ? mjGEOM_SPHERE : mjGEOM_CAPSULE, size, pos, nullptr, rgba.data());
    if (!sphere) {
      mjv_makeConnector(g, mjGEOM_CAPSULE, c.radius, c.p0.x(), c.p0.y(), c.p0.z(), c.p1.x(),
                        c.p1.y(), c.p1.z());
    }
    // mjv_initGeom in 2.2.2 leaves these unset (safety.md 8.4).
    g->objtype = mjOBJ_UNKNOWN;
    g->objid = -1;
    g->category = mjCAT_DECOR;
    g->segid = -1;
    ++scn->ngeom;
    ++added;
  }
  return added;
}

}  // namespace foresight::sim
