// Offscreen rendering of a model's fixed cameras into upright RGB images.
//
// One Renderer per Task instance (never shared between threads at the same time). It owns its
// GL context, mjvScene and mjrContext (all RAII). Render() makes the context current on the
// calling thread, so a Task may move between threads between calls.
//
// Sensor images never show geom group 3 (camera-hidden markers, spec §1.7) nor any site.
// Pixels: mjr_readPixels returns rows bottom-up; Render() flips them, so row 0 is the top.
#pragma once

#include <memory>
#include <vector>

#include <mujoco/mujoco.h>

#include "core/image.h"
#include "core/observation.h"
#include "sim/gl_context.h"
#include "sim/mujoco_ptr.h"

namespace muvla::sim {

// The pose of camera `camera_id` in the current state of `d` (kinematics up to date).
core::CameraPose ReadCameraPose(const mjModel* m, const mjData* d, int camera_id);

class Renderer {
 public:
  // `m` must outlive the renderer; width/height must fit the model's offscreen buffer
  // (<visual><global offwidth offheight>). Throws Error otherwise.
  Renderer(const mjModel* m, int width, int height);
  ~Renderer();  // frees MuJoCo's GL objects in its own context, then returns the context

  // Renders fixed camera `camera_id` of the current state of `d` (kinematics must be up to
  // date, i.e. after mj_forward) into `out` (resized to height×width×3).
  void Render(const mjModel* m, mjData* d, int camera_id, core::Image* out);

  // Renders several cameras of one state: the scene is built once, each camera re-aims it.
  void RenderCameras(const mjModel* m, mjData* d, const std::vector<int>& camera_ids,
                     std::vector<core::Image*> outs);

 private:
  int width_;
  int height_;
  GlContext gl_;
  MjvScenePtr scene_;
  MjrContextPtr context_;
  mjvOption option_;
  std::vector<unsigned char> rgb_;  // bottom-up read-back buffer
};

}  // namespace muvla::sim
