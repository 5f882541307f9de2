// Episode files: one demonstration (or rollout) per file, stored as safetensors so that any
// tool with the standard `safetensors` package can load it (see docs/FORMATS.md).
//
// Tensors (T = number of steps; obs_t is recorded before action_t):
//   image.<camera>  U8  (T, H, W, 3)   one per camera, in the order of `camera_names`
//   proprio         F32 (T, 7)
//   action          F32 (T, 7)         clipped to [-1, 1]
//   phase           U8  (T)            index into the metadata list "phase_names"
//   reward          F32 (T)
//   camera_pose.<camera> F32 (T, 13)   optional, for every camera or none: the pose before
//                                      step t's action (pos 3, row-major cam_xmat 9, fovy deg)
//   object_place   F32 (T, N, 3)      optional, with object_visible: privileged per-step object
//   object_visible U8  (T, N)         tracks (sim::Task::ObjectPlaces), 0/1, slot k by identity
// Metadata (string -> string): format ("muvla-episode"), format_version ("1"), task,
//   instruction, seed, cameras (comma list), phase_names (comma list), success_once,
//   data_sha256 (SHA-256 of the tensors' bytes in name order; absent in older files), and every
//   entry of `info` as "info.<key>" (e.g. info.cue_steps).
#pragma once

#include <array>
#include <cstdint>
#include <map>
#include <memory>
#include <string>
#include <vector>

#include "core/observation.h"

namespace muvla::core {
class MappedFile;
}

namespace muvla::data {

constexpr const char* kEpisodeFormat = "muvla-episode";
constexpr int kEpisodeFormatVersion = 1;

// One camera's frame bytes: owned in memory (recorded, or read with ImageStorage::kMemory), or a
// read-only view into a mapped episode file (ImageStorage::kMapped), which the view keeps open.
// Copies of a view share the mapping; growing a view first copies it into memory.
class ImageBytes {
 public:
  ImageBytes() = default;
  explicit ImageBytes(std::vector<uint8_t> owned) : owned_(std::move(owned)) {}
  ImageBytes(std::shared_ptr<const core::MappedFile> file, const uint8_t* data, size_t size)
      : file_(std::move(file)), view_(data), view_size_(size) {}

  const uint8_t* data() const { return file_ ? view_ : owned_.data(); }
  size_t size() const { return file_ ? view_size_ : owned_.size(); }
  bool mapped() const { return file_ != nullptr; }
  void Append(const uint8_t* bytes, size_t n);
  void Truncate(size_t n);  // keeps the first n bytes (n <= size())
  bool operator==(const ImageBytes& o) const;  // same bytes
  bool operator!=(const ImageBytes& o) const { return !(*this == o); }

 private:
  std::vector<uint8_t> owned_;
  std::shared_ptr<const core::MappedFile> file_;  // set: a view into it
  const uint8_t* view_ = nullptr;
  size_t view_size_ = 0;
};

// Where ReadEpisode puts the frames: copied into memory, or left in the mapped file (the page
// cache: no copy at load, shared between processes reading the same files, paged out under
// memory pressure instead of held).
enum class ImageStorage { kMemory, kMapped };

struct Episode {
  std::string task;
  std::string instruction;
  uint64_t seed = 0;
  bool success_once = false;
  std::vector<std::string> camera_names;     // e.g. {"base", "wrist"}
  int image_height = 0, image_width = 0;
  // images[c] holds T*H*W*3 bytes for camera c, frame-major.
  std::vector<ImageBytes> images;
  std::vector<core::Proprio> proprio;        // T
  std::vector<core::Action> actions;         // T
  std::vector<std::string> phases;           // T phase names
  std::vector<float> rewards;                // T
  std::map<std::string, double> info;        // per-episode latents (cue_steps, target, ...)
  // camera_poses[c] holds T*13 floats for camera c (core::CameraPose per step), or the vector
  // is empty when the source recorded no poses (then for no camera).
  std::vector<std::vector<float>> camera_poses;
  // Per-step object tracks (sim::Task::ObjectPlaces before step t's action), or none: num_objects
  // N = 0. object_places holds T*N*3 floats (world frame, m), object_visible T*N flags (0/1).
  int num_objects = 0;
  std::vector<float> object_places;
  std::vector<uint8_t> object_visible;

  int length() const { return int(actions.size()); }
  // Appends (obs_t, action_t, reward_t). The first call fixes cameras and image size, and
  // whether camera poses are recorded; later observations must match them (Error otherwise).
  void Append(const core::Observation& obs, const core::Action& action, float reward);
  // Appends step t's object tracks, after Append of step t: `places` (N × xyz) and `visible` (N
  // flags). The first call fixes N (≥ 1); a later N must match, and the tracks are recorded for
  // every step or none (WriteEpisode checks).
  void AppendObjects(const std::vector<std::array<float, 3>>& places,
                     const std::vector<uint8_t>& visible);
  bool has_object_tracks() const { return num_objects > 0; }
  // Frame t of camera c as an Image (copy).
  core::Image Frame(int camera, int t) const;
  bool has_camera_poses() const { return !camera_poses.empty(); }
  // Camera c's pose at step t (Error when the episode has none).
  core::CameraPose CameraPoseAt(int camera, int t) const;
  // Keeps the first n steps.
  void Truncate(int n);
};

// How much ReadEpisode checks: the structure (format, version, dtypes, shapes, that all T agree)
// always; with kChecksum also the data against the metadata's data_sha256 (reads every byte:
// `muvla collect` checks the episodes it resumes over; files written before the checksum
// existed have none and pass on their structure).
enum class EpisodeCheck { kStructure, kChecksum };

// Atomic write; records data_sha256, the SHA-256 of every tensor's bytes in name order.
void WriteEpisode(const std::string& path, const Episode& episode);
// Reads a file (mapped, see core::MappedFile); throws Error naming the file and the field.
Episode ReadEpisode(const std::string& path, ImageStorage images = ImageStorage::kMemory,
                    EpisodeCheck check = EpisodeCheck::kStructure);

}  // namespace muvla::data
