// What the running binary was built from (generated at build time by cmake/BuildCommit.cmake).
#pragma once

namespace muvla::core {

// The git commit of the source tree at build time; "unknown" outside a git checkout.
const char* BuildCommit();
// Whether tracked files differed from that commit when the binary was built.
bool BuildDirty();

}  // namespace muvla::core
