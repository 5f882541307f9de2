#include "core/error.h"

#include <cstring>

namespace muvla::core {

void Fail(const std::string& message, const char* file, int line) {
  const char* base = std::strrchr(file, '/');
  throw Error(fmt::format("{} [{}:{}]", message, base ? base + 1 : file, line));
}

}  // namespace muvla::core
