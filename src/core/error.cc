#include "core/error.h"

#include <cstring>

namespace muvla::core {

void Fail(const std::string& message, const char* file, int line) {
  const char* base = std::strrchr(file, '/');
  throw Error(fmt::format("{} [{}:{}]", message, base ? base + 1 : file, line));
}

}  // namespace muvla::core

#include "core/observation.h"

namespace muvla::core {

const Image& Observation::camera(const std::string& name) const {
  std::string names;
  for (const auto& [n, img] : cameras) {
    if (n == name) return img;
    names += (names.empty() ? "" : ", ") + n;
  }
  MUVLA_FAIL("observation has no camera '{}' (cameras: {})", name, names);
}

}  // namespace muvla::core
