// The message of the core::Error that a call throws, for tests that check what an error says.
#pragma once

#include <functional>
#include <string>

#include "core/error.h"

namespace muvla::testing {

// e.what() of the core::Error `fn` throws, or "" when it returns. Any other exception passes
// through, so a test sees a wrong kind of failure as a failure.
inline std::string ErrorOf(const std::function<void()>& fn) {
  try {
    fn();
  } catch (const core::Error& e) {
    return e.what();
  }
  return "";
}

}  // namespace muvla::testing
