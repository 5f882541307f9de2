// libFuzzer target for data::ReadEpisode (episode files). Contract: any bytes either read as an
// episode or throw core::Error, with both the structure and the checksum check, and with the
// frames copied or mapped; nothing else escapes, nothing reads out of bounds (ASan). An episode
// that reads writes back and reads again to the same steps.
#include <cstdint>
#include <cstdlib>

#include "core/error.h"
#include "data/episode.h"
#include "fuzz_file.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  using namespace muvla;
  const fuzz::InputFile in(data, size);
  data::Episode ep;
  try {
    ep = data::ReadEpisode(in.path(), data::ImageStorage::kMapped, data::EpisodeCheck::kChecksum);
  } catch (const core::Error&) {
    return 0;
  }
  data::Episode copied = data::ReadEpisode(in.path(), data::ImageStorage::kMemory);
  if (copied.images != ep.images || copied.actions != ep.actions || copied.phases != ep.phases)
    std::abort();
  for (int c = 0; c < int(ep.camera_names.size()); ++c)
    for (int t = 0; t < ep.length(); ++t) (void)ep.Frame(c, t);
  char dir[] = "/tmp/muvla-fuzz-XXXXXX";
  if (::mkdtemp(dir) == nullptr) std::abort();
  const std::string path = std::string(dir) + "/ep.safetensors";
  try {
    data::WriteEpisode(path, ep);
  } catch (const core::Error&) {
    // a reader accepts what the writer refuses (e.g. a phase name with a comma cannot be read)
    std::abort();
  }
  const data::Episode back = data::ReadEpisode(path, data::ImageStorage::kMemory,
                                               data::EpisodeCheck::kChecksum);
  ::unlink(path.c_str());
  ::rmdir(dir);
  if (back.length() != ep.length() || back.phases != ep.phases || back.images != ep.images ||
      back.seed != ep.seed || back.task != ep.task || back.info.size() != ep.info.size() ||
      back.num_objects != ep.num_objects || back.object_places != ep.object_places ||
      back.object_visible != ep.object_visible)
    std::abort();
  return 0;
}
