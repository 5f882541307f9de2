#include "sim/gl_context.h"

#include <GL/osmesa.h>

#include "core/error.h"

namespace muvla::sim {

namespace {
struct OsMesaDeleter {
  void operator()(osmesa_context* ctx) const { OSMesaDestroyContext(ctx); }
};
}  // namespace

struct GlContext::Impl {
  std::unique_ptr<osmesa_context, OsMesaDeleter> context;
  std::vector<unsigned char> buffer;  // default framebuffer, RGBA
  int width = 0;
  int height = 0;
};

GlContext::GlContext(int width, int height) : impl_(std::make_unique<Impl>()) {
  MUVLA_CHECK(width > 0 && height > 0, "GlContext: bad size {}x{}", width, height);
  impl_->width = width;
  impl_->height = height;
  impl_->buffer.assign(size_t(width) * height * 4, 0);
  impl_->context.reset(OSMesaCreateContextExt(OSMESA_RGBA, 24, 8, 0, nullptr));
  MUVLA_CHECK(impl_->context != nullptr,
              "OSMesaCreateContextExt failed (is libosmesa6 installed? scripts/setup)");
  MakeCurrent();
}

GlContext::~GlContext() = default;

void GlContext::MakeCurrent() {
  if (OSMesaGetCurrentContext() == impl_->context.get()) return;
  MUVLA_CHECK(OSMesaMakeCurrent(impl_->context.get(), impl_->buffer.data(), GL_UNSIGNED_BYTE,
                                impl_->width, impl_->height),
              "OSMesaMakeCurrent failed");
}

}  // namespace muvla::sim
