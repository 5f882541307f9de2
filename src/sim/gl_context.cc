#include "sim/gl_context.h"

#include <mutex>

#include <GL/osmesa.h>

#include "core/error.h"

namespace muvla::sim {

namespace {

struct OsMesaDeleter {
  void operator()(osmesa_context* ctx) const { OSMesaDestroyContext(ctx); }
};

// Contexts kept for reuse. llvmpipe compiles its shader variants per context, so a fresh context
// costs ~20-30 ms of LLVM on its first frames; a task made again (every evaluated task makes
// num_envs of them) takes one that has them compiled already.
constexpr size_t kMaxPooledContexts = 64;

}  // namespace

struct GlContext::Impl {
  std::unique_ptr<osmesa_context, OsMesaDeleter> context;
  std::vector<unsigned char> buffer;  // default framebuffer, RGBA
  int width = 0;
  int height = 0;
};

namespace {

std::mutex& PoolMutex() {
  static std::mutex mu;
  return mu;
}

std::vector<std::unique_ptr<GlContext::Impl>>& Pool() {
  static auto* pool = new std::vector<std::unique_ptr<GlContext::Impl>>();  // never destroyed:
  return *pool;  // contexts may be released during static destruction
}

}  // namespace

GlContext::GlContext(int width, int height) {
  MUVLA_CHECK(width > 0 && height > 0, "GlContext: bad size {}x{}", width, height);
  {
    std::lock_guard<std::mutex> lock(PoolMutex());
    auto& pool = Pool();
    for (auto it = pool.begin(); it != pool.end(); ++it) {
      if ((*it)->width == width && (*it)->height == height) {
        impl_ = std::move(*it);
        pool.erase(it);
        break;
      }
    }
  }
  if (!impl_) {
    impl_ = std::make_unique<Impl>();
    impl_->width = width;
    impl_->height = height;
    impl_->buffer.assign(size_t(width) * height * 4, 0);
    impl_->context.reset(OSMesaCreateContextExt(OSMESA_RGBA, 24, 8, 0, nullptr));
    MUVLA_CHECK(impl_->context != nullptr,
                "OSMesaCreateContextExt failed (is libosmesa6 installed? scripts/setup)");
  }
  MakeCurrent();
}

GlContext::~GlContext() {
  if (!impl_) return;
  std::lock_guard<std::mutex> lock(PoolMutex());
  if (Pool().size() < kMaxPooledContexts) Pool().push_back(std::move(impl_));
}

size_t GlContext::PooledContexts() {
  std::lock_guard<std::mutex> lock(PoolMutex());
  return Pool().size();
}

void GlContext::MakeCurrent() {
  if (OSMesaGetCurrentContext() == impl_->context.get()) return;
  MUVLA_CHECK(OSMesaMakeCurrent(impl_->context.get(), impl_->buffer.data(), GL_UNSIGNED_BYTE,
                                impl_->width, impl_->height),
              "OSMesaMakeCurrent failed");
}

}  // namespace muvla::sim
