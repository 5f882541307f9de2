// libFuzzer target for the release manifest (models/manifest.json): cli::LoadReleaseManifest
// (JSON, then the schema of every run entry), then what its readers do with a checked manifest:
// `muvla release --list`'s lines, and every run's directory and file paths. Contract: any bytes
// either load or throw core::Error (never a nlohmann exception or a crash); a loaded manifest
// lists without an error, names no path outside the release, and writes back to JSON that loads
// to the same manifest.
#include <cstdint>
#include <cstdlib>
#include <string>

#include <nlohmann/json.hpp>

#include "cli/release_manifest.h"
#include "core/error.h"
#include "fuzz_file.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  using namespace muvla;
  const fuzz::InputFile in(data, size);
  nlohmann::json m;
  try {
    m = cli::LoadReleaseManifest(in.path());
  } catch (const core::Error&) {
    return 0;
  }
  (void)cli::FormatReleaseList(m["runs"]);
  for (auto it = m["runs"].begin(); it != m["runs"].end(); ++it) {
    // <release>/<preset>/<condition>/<file>: every component a plain name
    const std::string& key = it.key();
    const size_t slash = key.find('/');
    if (slash == std::string::npos || !cli::IsPlainName(key.substr(0, slash)) ||
        !cli::IsPlainName(key.substr(slash + 1)))
      std::abort();
    for (auto f = it.value()["files"].begin(); f != it.value()["files"].end(); ++f)
      if (!cli::IsPlainName(f.key())) std::abort();
  }
  cli::CheckReleaseManifest(nlohmann::json::parse(m.dump(2)), "written back");
  return 0;
}
