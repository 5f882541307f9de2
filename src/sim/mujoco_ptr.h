// RAII handles for every MuJoCo and GL object the simulator owns: each C handle lives in a
// std::unique_ptr with a deleter, so no code path leaks a model, a data block or a context.
//
// Ownership rules (see formats-and-platform §9.5):
//   - an mjModel is compiled once per task variant and shared read-only (shared_ptr<const>),
//   - each Task instance owns its mjData, its IK scratch mjData and its Renderer.
#pragma once

#include <memory>

#include <mujoco/mujoco.h>

namespace muvla::sim {

struct MjModelDeleter {
  void operator()(mjModel* m) const { mj_deleteModel(m); }
};
struct MjDataDeleter {
  void operator()(mjData* d) const { mj_deleteData(d); }
};
struct MjvSceneDeleter {
  void operator()(mjvScene* s) const {
    mjv_freeScene(s);
    delete s;
  }
};
struct MjrContextDeleter {
  void operator()(mjrContext* c) const {
    mjr_freeContext(c);
    delete c;
  }
};

using MjModelPtr = std::unique_ptr<mjModel, MjModelDeleter>;
using MjDataPtr = std::unique_ptr<mjData, MjDataDeleter>;
using MjvScenePtr = std::unique_ptr<mjvScene, MjvSceneDeleter>;
using MjrContextPtr = std::unique_ptr<mjrContext, MjrContextDeleter>;
// A compiled model shared read-only between Task instances (and threads).
using SharedModel = std::shared_ptr<const mjModel>;

}  // namespace muvla::sim
