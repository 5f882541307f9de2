// Episode files as safetensors (layout in episode.h and docs/FORMATS.md). The reader checks
// format, version, dtypes and shapes, and that every per-step field has the same T; each error
// names the file and the field.
#include "data/episode.h"

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstdlib>
#include <cstring>

#include <fmt/format.h>

#include "core/error.h"
#include "core/files.h"
#include "core/safetensors.h"

namespace muvla::data {

namespace {

using core::DType;
using core::TensorData;

std::vector<std::string> SplitCommas(const std::string& s) {
  std::vector<std::string> out;
  size_t start = 0;
  while (true) {
    size_t comma = s.find(',', start);
    out.push_back(s.substr(start, comma == std::string::npos ? std::string::npos : comma - start));
    if (comma == std::string::npos) break;
    start = comma + 1;
  }
  return out;
}

std::string JoinCommas(const std::vector<std::string>& items) {
  std::string out;
  for (size_t i = 0; i < items.size(); ++i) out += (i ? "," : "") + items[i];
  return out;
}

std::string ShapeString(const std::vector<int64_t>& shape) {
  std::string s = "(";
  for (size_t i = 0; i < shape.size(); ++i) s += (i ? ", " : "") + std::to_string(shape[i]);
  return s + ")";
}

// SHA-256 over every tensor's bytes in name order (`bytes_of(t)` points at tensor t's bytes):
// what the file recorded, whatever order the writer laid the tensors out in.
template <class BytesOf>
std::string TensorsSha256(const core::SafetensorsFile& file, BytesOf bytes_of) {
  core::Sha256Hasher h;
  for (const auto& [name, t] : file.tensors)
    h.Update(bytes_of(t), size_t(t.numel()) * core::DTypeSize(t.dtype));
  return h.HexDigest();
}

// Checks dtype and shape of tensor `name`; -1 in `expect` matches any size.
const TensorData& CheckTensor(const core::SafetensorsFile& file, const std::string& path,
                              const std::string& name, DType dtype,
                              const std::vector<int64_t>& expect) {
  MUVLA_CHECK(file.has(name), "episode '{}': field '{}' is missing", path, name);
  const TensorData& t = file.at(name);
  bool ok = t.dtype == dtype && t.shape.size() == expect.size();
  for (size_t i = 0; ok && i < expect.size(); ++i) ok = expect[i] < 0 || expect[i] == t.shape[i];
  if (!ok) {
    std::string want = "(";
    for (size_t i = 0; i < expect.size(); ++i) {
      want += (i ? ", " : "") + (expect[i] < 0 ? std::string("*") : std::to_string(expect[i]));
    }
    MUVLA_FAIL("episode '{}': field '{}': expected {} {}), got {} {}", path, name,
               core::DTypeName(dtype), want, core::DTypeName(t.dtype), ShapeString(t.shape));
  }
  return t;
}

const std::string& Meta(const core::SafetensorsFile& file, const std::string& path,
                        const std::string& key) {
  auto it = file.metadata.find(key);
  MUVLA_CHECK(it != file.metadata.end(), "episode '{}': metadata field '{}' is missing", path, key);
  return it->second;
}

constexpr int kPoseFloats = 13;  // pos 3, xmat 9, fovy 1

}  // namespace

void ImageBytes::Append(const uint8_t* bytes, size_t n) {
  if (file_) {  // a view grows in memory
    owned_.assign(view_, view_ + view_size_);
    file_.reset();
    view_ = nullptr;
    view_size_ = 0;
  }
  owned_.insert(owned_.end(), bytes, bytes + n);
}

void ImageBytes::Truncate(size_t n) {
  MUVLA_CHECK(n <= size(), "ImageBytes::Truncate: {} bytes, has only {}", n, size());
  if (file_) {
    view_size_ = n;
  } else {
    owned_.resize(n);
  }
}

bool ImageBytes::operator==(const ImageBytes& o) const {
  return size() == o.size() && (size() == 0 || std::memcmp(data(), o.data(), size()) == 0);
}

void Episode::Append(const core::Observation& obs, const core::Action& action, float reward) {
  // the first call fixes the cameras and image size
  if (images.empty()) {
    if (camera_names.empty()) {
      for (const auto& [name, img] : obs.cameras) camera_names.push_back(name);
    }
    MUVLA_CHECK(camera_names.size() == obs.cameras.size(),
                "Episode::Append: {} cameras expected, observation has {}", camera_names.size(),
                obs.cameras.size());
    if (!obs.cameras.empty()) {
      image_height = obs.cameras[0].second.height;
      image_width = obs.cameras[0].second.width;
    }
    images.assign(camera_names.size(), {});
    camera_poses.assign(obs.camera_poses.empty() ? 0 : camera_names.size(), {});
    if (instruction.empty()) instruction = obs.instruction;
  }
  MUVLA_CHECK(obs.cameras.size() == camera_names.size(),
              "Episode::Append: step {}: {} cameras, episode has {}", length(), obs.cameras.size(),
              camera_names.size());
  for (size_t c = 0; c < camera_names.size(); ++c) {
    const auto& [name, img] = obs.cameras[c];
    MUVLA_CHECK(name == camera_names[c],
                "Episode::Append: step {}: camera {} is '{}', expected "
                "'{}'",
                length(), c, name, camera_names[c]);
    MUVLA_CHECK(img.height == image_height && img.width == image_width && img.channels == 3 &&
                    img.pixels.size() == size_t(image_height) * image_width * 3,
                "Episode::Append: step {}: camera '{}' is {}x{}x{}, expected {}x{}x3", length(),
                name, img.height, img.width, img.channels, image_height, image_width);
  }
  MUVLA_CHECK(obs.camera_poses.size() == camera_poses.size(),
              "Episode::Append: step {}: {} camera poses, the episode records {}", length(),
              obs.camera_poses.size(), camera_poses.size());
  for (size_t c = 0; c < camera_names.size(); ++c) {
    const auto& px = obs.cameras[c].second.pixels;
    images[c].Append(px.data(), px.size());
  }
  for (size_t c = 0; c < camera_poses.size(); ++c) {
    const core::CameraPose& pose = obs.camera_poses[c];
    std::vector<float>& out = camera_poses[c];
    out.insert(out.end(), pose.pos.begin(), pose.pos.end());
    out.insert(out.end(), pose.xmat.begin(), pose.xmat.end());
    out.push_back(float(pose.fovy_deg));
  }
  proprio.push_back(obs.proprio);
  core::Action clipped;
  for (int d = 0; d < core::kActionDim; ++d) clipped[d] = std::clamp(action[d], -1.0f, 1.0f);
  actions.push_back(clipped);
  phases.push_back(obs.phase);
  rewards.push_back(reward);
}

core::Image Episode::Frame(int camera, int t) const {
  MUVLA_CHECK(camera >= 0 && camera < int(images.size()),
              "Episode::Frame: camera {} out of "
              "range [0, {})",
              camera, images.size());
  MUVLA_CHECK(t >= 0 && t < length(), "Episode::Frame: t {} out of range [0, {})", t, length());
  core::Image img(image_height, image_width, 3);
  const size_t frame = img.pixels.size();
  std::memcpy(img.pixels.data(), images[camera].data() + size_t(t) * frame, frame);
  return img;
}

core::CameraPose Episode::CameraPoseAt(int camera, int t) const {
  MUVLA_CHECK(camera >= 0 && camera < int(camera_poses.size()),
              "Episode::CameraPoseAt: camera {} out of range [0, {}) (episode of {}, seed {})",
              camera, camera_poses.size(), task, seed);
  MUVLA_CHECK(t >= 0 && t < length(), "Episode::CameraPoseAt: t {} out of range [0, {})", t,
              length());
  const float* p = camera_poses[camera].data() + size_t(t) * kPoseFloats;
  core::CameraPose pose;
  std::copy(p, p + 3, pose.pos.begin());
  std::copy(p + 3, p + 12, pose.xmat.begin());
  pose.fovy_deg = p[12];
  return pose;
}

void Episode::AppendObjects(const std::vector<std::array<float, 3>>& places,
                            const std::vector<uint8_t>& visible) {
  const int n = int(places.size());
  MUVLA_CHECK(n >= 1 && visible.size() == places.size(),
              "Episode::AppendObjects: {} places and {} visibility flags (want as many, >= 1)",
              places.size(), visible.size());
  MUVLA_CHECK(num_objects == 0 || n == num_objects,
              "Episode::AppendObjects: {} objects at step {}, the episode tracks {}", n,
              object_visible.size() / size_t(num_objects), num_objects);
  num_objects = n;
  MUVLA_CHECK(object_visible.size() / size_t(n) + 1 == size_t(length()),
              "Episode::AppendObjects: the tracks of step {} come after step {} was appended",
              object_visible.size() / size_t(n), length() - 1);
  for (int k = 0; k < n; ++k) {
    MUVLA_CHECK(visible[size_t(k)] <= 1, "Episode::AppendObjects: object {} visibility {} is not 0/1",
                k, int(visible[size_t(k)]));
    object_places.insert(object_places.end(), places[size_t(k)].begin(), places[size_t(k)].end());
    object_visible.push_back(visible[size_t(k)]);
  }
}

void Episode::Truncate(int n) {
  MUVLA_CHECK(n >= 0 && n <= length(), "Episode::Truncate: n {} out of range [0, {}]", n, length());
  const size_t frame = size_t(image_height) * image_width * 3;
  for (auto& cam : images) cam.Truncate(size_t(n) * frame);
  for (auto& cam : camera_poses) cam.resize(size_t(n) * kPoseFloats);
  object_places.resize(size_t(n) * num_objects * 3);
  object_visible.resize(size_t(n) * num_objects);
  proprio.resize(n);
  actions.resize(n);
  phases.resize(n);
  rewards.resize(n);
}

void WriteEpisode(const std::string& path, const Episode& ep) {
  const int T = ep.length();
  MUVLA_CHECK(T > 0, "WriteEpisode '{}': episode has no steps", path);
  MUVLA_CHECK(
      int(ep.proprio.size()) == T && int(ep.phases.size()) == T && int(ep.rewards.size()) == T,
      "WriteEpisode '{}': T disagrees: {} actions, {} proprio, {} phases, {} rewards", path, T,
      ep.proprio.size(), ep.phases.size(), ep.rewards.size());
  MUVLA_CHECK(ep.images.size() == ep.camera_names.size(),
              "WriteEpisode '{}': {} image streams "
              "for {} cameras",
              path, ep.images.size(), ep.camera_names.size());
  const size_t frame = size_t(ep.image_height) * ep.image_width * 3;

  core::SafetensorsFile file;
  for (size_t c = 0; c < ep.camera_names.size(); ++c) {
    const std::string& name = ep.camera_names[c];
    MUVLA_CHECK(!name.empty() && name.find(',') == std::string::npos,
                "WriteEpisode '{}': bad "
                "camera name '{}' (must be non-empty, without commas)",
                path, name);
    MUVLA_CHECK(ep.images[c].size() == size_t(T) * frame,
                "WriteEpisode '{}': camera '{}' has "
                "{} bytes, expected T*H*W*3 = {}*{}*{}*3",
                path, name, ep.images[c].size(), T, ep.image_height, ep.image_width);
    file.tensors["image." + name] =
        core::MakeTensor(DType::kU8, {T, ep.image_height, ep.image_width, 3}, ep.images[c].data());
  }
  MUVLA_CHECK(ep.camera_poses.empty() || ep.camera_poses.size() == ep.camera_names.size(),
              "WriteEpisode '{}': {} camera pose streams for {} cameras", path,
              ep.camera_poses.size(), ep.camera_names.size());
  for (size_t c = 0; c < ep.camera_poses.size(); ++c) {
    MUVLA_CHECK(ep.camera_poses[c].size() == size_t(T) * kPoseFloats,
                "WriteEpisode '{}': camera '{}' has {} pose floats, expected T*13 = {}", path,
                ep.camera_names[c], ep.camera_poses[c].size(), size_t(T) * kPoseFloats);
    file.tensors["camera_pose." + ep.camera_names[c]] =
        core::MakeTensor(DType::kF32, {T, kPoseFloats}, ep.camera_poses[c].data());
  }
  if (ep.num_objects > 0) {
    const int64_t N = ep.num_objects;
    MUVLA_CHECK(ep.object_places.size() == size_t(T * N * 3) && ep.object_visible.size() == size_t(T * N),
                "WriteEpisode '{}': object tracks of {} places and {} flags, expected T*N*3 = {} "
                "and T*N = {} (T {}, N {})", path, ep.object_places.size(),
                ep.object_visible.size(), T * N * 3, T * N, T, N);
    file.tensors["object_place"] = core::MakeTensor(DType::kF32, {T, N, 3}, ep.object_places.data());
    file.tensors["object_visible"] = core::MakeTensor(DType::kU8, {T, N}, ep.object_visible.data());
  }
  file.tensors["proprio"] =
      core::MakeTensor(DType::kF32, {T, core::kProprioDim}, ep.proprio.data());
  file.tensors["action"] = core::MakeTensor(DType::kF32, {T, core::kActionDim}, ep.actions.data());
  file.tensors["reward"] = core::MakeTensor(DType::kF32, {T}, ep.rewards.data());

  // phases as indices into the list of distinct names, in order of first appearance
  std::vector<std::string> phase_names;
  std::vector<uint8_t> phase_index(T);
  for (int t = 0; t < T; ++t) {
    const std::string& p = ep.phases[t];
    MUVLA_CHECK(p.find(',') == std::string::npos,
                "WriteEpisode '{}': phase name '{}' contains "
                "a comma",
                path, p);
    auto it = std::find(phase_names.begin(), phase_names.end(), p);
    if (it == phase_names.end()) {
      MUVLA_CHECK(phase_names.size() < 256, "WriteEpisode '{}': more than 256 phase names", path);
      phase_names.push_back(p);
      it = phase_names.end() - 1;
    }
    phase_index[t] = uint8_t(it - phase_names.begin());
  }
  file.tensors["phase"] = core::MakeTensor(DType::kU8, {T}, phase_index.data());

  file.metadata["format"] = kEpisodeFormat;
  file.metadata["format_version"] = std::to_string(kEpisodeFormatVersion);
  file.metadata["task"] = ep.task;
  file.metadata["instruction"] = ep.instruction;
  file.metadata["seed"] = std::to_string(ep.seed);
  file.metadata["cameras"] = JoinCommas(ep.camera_names);
  file.metadata["phase_names"] = JoinCommas(phase_names);
  file.metadata["success_once"] = ep.success_once ? "true" : "false";
  for (const auto& [key, value] : ep.info) {
    file.metadata["info." + key] = fmt::format("{:.17g}", value);
  }
  file.metadata["data_sha256"] =
      TensorsSha256(file, [](const TensorData& t) { return t.bytes.data(); });
  core::WriteSafetensors(path, file);
}

Episode ReadEpisode(const std::string& path, ImageStorage storage, EpisodeCheck check) {
  // every field is checked from the header; the small ones are copied, the frames copied or
  // left in the mapping
  const std::shared_ptr<const core::MappedFile> mapped = core::MappedFile::Open(path);
  const core::SafetensorsFile file =
      core::ParseSafetensorsLayout(mapped->data(), mapped->size(), path);
  auto bytes = [&](const TensorData& t) { return mapped->data() + t.file_offset; };
  auto copy = [&](const TensorData& t, void* out) {
    std::memcpy(out, bytes(t), size_t(t.numel()) * core::DTypeSize(t.dtype));
  };

  // format and version first, so a foreign file gets the clearest message
  const std::string& format = Meta(file, path, "format");
  MUVLA_CHECK(format == kEpisodeFormat,
              "episode '{}': metadata field 'format' is '{}', expected "
              "'{}' (not a muvla episode file)",
              path, format, kEpisodeFormat);
  const std::string& version = Meta(file, path, "format_version");
  MUVLA_CHECK(version == std::to_string(kEpisodeFormatVersion),
              "episode '{}': metadata field "
              "'format_version' is '{}', this build reads version {}; regenerate the dataset "
              "with `muvla collect`",
              path, version, kEpisodeFormatVersion);

  if (check == EpisodeCheck::kChecksum && file.metadata.count("data_sha256") > 0) {
    const std::string have = TensorsSha256(file, bytes);
    MUVLA_CHECK(have == file.metadata.at("data_sha256"),
                "episode '{}': the recorded data do not match their checksum (data_sha256 {}, "
                "the bytes hash to {}): the file is corrupt", path,
                file.metadata.at("data_sha256").substr(0, 12), have.substr(0, 12));
  }

  Episode ep;
  ep.task = Meta(file, path, "task");
  ep.instruction = Meta(file, path, "instruction");
  const std::string& seed = Meta(file, path, "seed");
  errno = 0;
  char* end = nullptr;
  ep.seed = std::strtoull(seed.c_str(), &end, 10);
  MUVLA_CHECK(!seed.empty() && errno == 0 && *end == '\0' && seed[0] != '-',
              "episode '{}': metadata field 'seed' is '{}', expected an unsigned integer", path,
              seed);
  const std::string& success = Meta(file, path, "success_once");
  MUVLA_CHECK(success == "true" || success == "false",
              "episode '{}': metadata field "
              "'success_once' is '{}', expected 'true' or 'false'",
              path, success);
  ep.success_once = success == "true";
  for (const auto& [key, value] : file.metadata) {
    if (key.rfind("info.", 0) != 0) continue;
    errno = 0;
    double v = std::strtod(value.c_str(), &end);
    MUVLA_CHECK(!value.empty() && errno == 0 && *end == '\0',
                "episode '{}': metadata field '{}' "
                "is '{}', expected a number",
                path, key, value);
    ep.info[key.substr(5)] = v;
  }

  // per-step tensors: T from the action tensor, every other field must agree
  const TensorData& action = CheckTensor(file, path, "action", DType::kF32, {-1, core::kActionDim});
  const int64_t T = action.shape[0];
  MUVLA_CHECK(T > 0, "episode '{}': field 'action' has T = 0 steps", path);
  const TensorData& proprio =
      CheckTensor(file, path, "proprio", DType::kF32, {T, core::kProprioDim});
  const TensorData& reward = CheckTensor(file, path, "reward", DType::kF32, {T});
  const TensorData& phase = CheckTensor(file, path, "phase", DType::kU8, {T});
  ep.actions.resize(T);
  copy(action, ep.actions.data());
  ep.proprio.resize(T);
  copy(proprio, ep.proprio.data());
  ep.rewards.resize(T);
  copy(reward, ep.rewards.data());
  // a NaN label or state would poison training (found by fuzz/episode_fuzz.cc)
  const auto check_finite = [&](const char* field, const float* v, int64_t per_step) {
    for (int64_t i = 0; i < T * per_step; ++i)
      MUVLA_CHECK(std::isfinite(v[i]), "episode '{}': field '{}' holds a non-finite value ({}) at "
                  "t = {}", path, field, v[i], i / per_step);
  };
  check_finite("action", ep.actions.data()->data(), core::kActionDim);
  check_finite("proprio", ep.proprio.data()->data(), core::kProprioDim);
  check_finite("reward", ep.rewards.data(), 1);
  std::vector<std::string> phase_names = SplitCommas(Meta(file, path, "phase_names"));
  ep.phases.resize(T);
  for (int64_t t = 0; t < T; ++t) {
    uint8_t idx = bytes(phase)[t];
    MUVLA_CHECK(idx < phase_names.size(),
                "episode '{}': field 'phase' at t = {} is {}, but "
                "metadata 'phase_names' lists only {} names",
                path, t, idx, phase_names.size());
    ep.phases[t] = phase_names[idx];
  }

  // images, one tensor per camera in the metadata order, all the same H and W
  const std::string& cameras = Meta(file, path, "cameras");
  if (!cameras.empty()) ep.camera_names = SplitCommas(cameras);
  for (size_t c = 0; c < ep.camera_names.size(); ++c) {
    const std::string name = "image." + ep.camera_names[c];
    const TensorData& img =
        CheckTensor(file, path, name, DType::kU8,
                    {T, c == 0 ? -1 : ep.image_height, c == 0 ? -1 : ep.image_width, 3});
    if (c == 0) {
      ep.image_height = int(img.shape[1]);
      ep.image_width = int(img.shape[2]);
    }
    const size_t n = size_t(img.numel());
    ep.images.push_back(storage == ImageStorage::kMapped
                            ? ImageBytes(mapped, bytes(img), n)
                            : ImageBytes(std::vector<uint8_t>(bytes(img), bytes(img) + n)));
  }
  // camera poses: for every camera or for none
  size_t poses = 0;
  for (const std::string& cam : ep.camera_names) poses += file.has("camera_pose." + cam);
  MUVLA_CHECK(poses == 0 || poses == ep.camera_names.size(),
              "episode '{}': {} of the {} cameras have a 'camera_pose.<camera>' field (want all "
              "or none)", path, poses, ep.camera_names.size());
  for (size_t c = 0; poses > 0 && c < ep.camera_names.size(); ++c) {
    const TensorData& pose = CheckTensor(file, path, "camera_pose." + ep.camera_names[c],
                                         DType::kF32, {T, kPoseFloats});
    ep.camera_poses.emplace_back(size_t(T) * kPoseFloats);
    copy(pose, ep.camera_poses.back().data());
    for (size_t i = 0; i < ep.camera_poses.back().size(); ++i)
      MUVLA_CHECK(std::isfinite(ep.camera_poses.back()[i]),
                  "episode '{}': field 'camera_pose.{}' holds a non-finite value at t = {}", path,
                  ep.camera_names[c], i / kPoseFloats);
  }
  // object tracks: both fields or neither, N >= 1, finite places, 0/1 flags
  MUVLA_CHECK(file.has("object_place") == file.has("object_visible"),
              "episode '{}': field '{}' without '{}' (the object tracks need both)", path,
              file.has("object_place") ? "object_place" : "object_visible",
              file.has("object_place") ? "object_visible" : "object_place");
  if (file.has("object_place")) {
    const TensorData& place = CheckTensor(file, path, "object_place", DType::kF32, {T, -1, 3});
    const int64_t N = place.shape[1];
    MUVLA_CHECK(N >= 1 && N <= 1024, "episode '{}': field 'object_place' tracks {} objects (want "
                "1 to 1024)", path, N);
    const TensorData& visible = CheckTensor(file, path, "object_visible", DType::kU8, {T, N});
    ep.num_objects = int(N);
    ep.object_places.resize(size_t(T * N * 3));
    copy(place, ep.object_places.data());
    check_finite("object_place", ep.object_places.data(), N * 3);
    ep.object_visible.assign(bytes(visible), bytes(visible) + T * N);
    for (int64_t i = 0; i < T * N; ++i)
      MUVLA_CHECK(ep.object_visible[size_t(i)] <= 1, "episode '{}': field 'object_visible' is {} "
                  "at t = {}, object {} (want 0 or 1)", path, int(ep.object_visible[size_t(i)]),
                  i / N, i % N);
  }
  for (const auto& [name, t] : file.tensors) {
    if (name.rfind("camera_pose.", 0) == 0) {
      MUVLA_CHECK(std::find(ep.camera_names.begin(), ep.camera_names.end(), name.substr(12)) !=
                      ep.camera_names.end(),
                  "episode '{}': field '{}' is not listed in metadata 'cameras' ('{}')", path,
                  name, cameras);
    }
    if (name.rfind("image.", 0) != 0) continue;
    auto it = std::find(ep.camera_names.begin(), ep.camera_names.end(), name.substr(6));
    MUVLA_CHECK(it != ep.camera_names.end(),
                "episode '{}': field '{}' is not listed in metadata "
                "'cameras' ('{}')",
                path, name, cameras);
  }
  return ep;
}

}  // namespace muvla::data
