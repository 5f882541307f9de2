// A headless OpenGL context for MuJoCo's renderer: OSMesa (Mesa's software rasteriser).
//
// Platform choice (formats-and-platform §9.1-9.3): libmujoco binds GL lazily through glad and
// caches the platform once per process, so muvla links exactly one platform: OSMesa. It needs
// no display, no GPU and no environment variables, and it renders bit-identically run to run.
//
// Threading: one GlContext per renderer; MakeCurrent() binds it to the *calling* thread and
// must be called before every batch of GL work (a Task may be driven by different threads over
// its lifetime, and several Tasks may share one thread).
//
// Reuse: a destroyed GlContext returns its OSMesa context to a process-wide pool, and a new
// one of the same size takes it from there (llvmpipe's compiled shader variants live in the
// context; compiling them is most of the cost of a new task). Whoever owns GL objects in it
// (MuJoCo's mjrContext) must free them, with the context current, before destroying it.
// Rendering through a reused context is bit-identical (tested).
#pragma once

#include <memory>
#include <vector>

namespace muvla::sim {

class GlContext {
 public:
  // Creates an RGBA context with a 24-bit depth and 8-bit stencil buffer and a default
  // framebuffer of width×height (MuJoCo renders into its own offscreen FBO). Throws Error.
  GlContext(int width, int height);
  ~GlContext();
  GlContext(const GlContext&) = delete;
  GlContext& operator=(const GlContext&) = delete;

  // Makes this context current on the calling thread. Throws Error on failure.
  void MakeCurrent();

  // Contexts waiting in the pool for reuse.
  static size_t PooledContexts();

  struct Impl;  // public for the pool of reusable contexts (gl_context.cc)

 private:
  std::unique_ptr<Impl> impl_;
};

}  // namespace muvla::sim
