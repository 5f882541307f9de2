#include "sim/renderer.h"

#include <algorithm>
#include <cstring>

#include "core/error.h"

namespace muvla::sim {

namespace {
constexpr int kMaxSceneGeoms = 2000;
constexpr int kHiddenMarkerGroup = 3;  // camera-hidden markers (spec §1.7)
}  // namespace

Renderer::Renderer(const mjModel* m, int width, int height)
    : width_(width), height_(height), gl_(width, height) {
  MUVLA_CHECK(width <= m->vis.global.offwidth && height <= m->vis.global.offheight,
              "Renderer: {}x{} does not fit the model's offscreen buffer {}x{}", width, height,
              m->vis.global.offwidth, m->vis.global.offheight);
  scene_.reset(new mjvScene);
  mjv_defaultScene(scene_.get());
  mjv_makeScene(m, scene_.get(), kMaxSceneGeoms);
  context_.reset(new mjrContext);
  mjr_defaultContext(context_.get());
  gl_.MakeCurrent();
  mjr_makeContext(m, context_.get(), mjFONTSCALE_100);
  mjr_setBuffer(mjFB_OFFSCREEN, context_.get());
  MUVLA_CHECK(context_->currentBuffer == mjFB_OFFSCREEN,
              "Renderer: MuJoCo has no offscreen framebuffer (OSMesa context without FBO?)");
  mjv_defaultOption(&option_);
  option_.geomgroup[kHiddenMarkerGroup] = 0;
  for (int g = 0; g < mjNGROUP; ++g) option_.sitegroup[g] = 0;
  rgb_.resize(size_t(width) * height * 3);
}

Renderer::~Renderer() {
  gl_.MakeCurrent();
  context_.reset();
}

void Renderer::Render(const mjModel* m, mjData* d, int camera_id, core::Image* out) {
  RenderCameras(m, d, {camera_id}, {out});
}

core::CameraPose ReadCameraPose(const mjModel* m, const mjData* d, int camera_id) {
  MUVLA_CHECK(camera_id >= 0 && camera_id < m->ncam, "ReadCameraPose: camera id {} (model has {})",
              camera_id, m->ncam);
  core::CameraPose pose;
  std::copy(d->cam_xpos + 3 * camera_id, d->cam_xpos + 3 * camera_id + 3, pose.pos.begin());
  std::copy(d->cam_xmat + 9 * camera_id, d->cam_xmat + 9 * camera_id + 9, pose.xmat.begin());
  pose.fovy_deg = m->cam_fovy[camera_id];
  return pose;
}

void Renderer::RenderCameras(const mjModel* m, mjData* d, const std::vector<int>& camera_ids,
                             std::vector<core::Image*> outs) {
  MUVLA_CHECK(camera_ids.size() == outs.size(), "RenderCameras: {} cameras, {} outputs",
              camera_ids.size(), outs.size());
  gl_.MakeCurrent();
  mjr_setBuffer(mjFB_OFFSCREEN, context_.get());
  const mjrRect viewport{0, 0, width_, height_};
  for (size_t i = 0; i < camera_ids.size(); ++i) {
    MUVLA_CHECK(camera_ids[i] >= 0 && camera_ids[i] < m->ncam, "RenderCameras: bad camera {}",
                camera_ids[i]);
    mjvCamera camera;
    mjv_defaultCamera(&camera);
    camera.type = mjCAMERA_FIXED;
    camera.fixedcamid = camera_ids[i];
    if (i == 0) {
      mjv_updateScene(m, d, &option_, nullptr, &camera, mjCAT_ALL, scene_.get());
    } else {
      mjv_updateCamera(m, d, &camera, scene_.get());  // same geoms, new viewpoint
    }
    mjr_render(viewport, scene_.get(), context_.get());
    mjr_readPixels(rgb_.data(), nullptr, viewport, context_.get());
    core::Image& img = *outs[i];
    if (img.height != height_ || img.width != width_ || img.channels != 3) {
      img = core::Image(height_, width_, 3);
    }
    const size_t row = size_t(width_) * 3;
    for (int y = 0; y < height_; ++y) {  // bottom-up -> top row first
      std::memcpy(img.pixels.data() + size_t(y) * row,
                  rgb_.data() + size_t(height_ - 1 - y) * row, row);
    }
  }
}

}  // namespace muvla::sim
