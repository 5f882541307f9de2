// Tests for data/episode: Append/Frame/Truncate, the on-disk layout, the write/read round trip
// and refusal of corrupt files with the file and field named.
#include "data/episode.h"

#include <cmath>
#include <functional>

#include <gtest/gtest.h>

#include "core/error.h"
#include "core/files.h"
#include "core/safetensors.h"
#include "test_episodes.h"

namespace muvla::data {
namespace {

using testing::MakeEpisode;
using testing::MakeTempDir;

TEST(EpisodeTest, AppendFrameTruncate) {
  Episode ep = MakeEpisode(3, 10);
  EXPECT_EQ(ep.length(), 10);
  EXPECT_EQ(ep.camera_names, (std::vector<std::string>{"base", "wrist1"}));
  EXPECT_EQ(ep.image_height, 6);
  EXPECT_EQ(ep.image_width, 8);
  EXPECT_EQ(ep.instruction, "pick cube 3");
  core::Image f = ep.Frame(1, 4);
  EXPECT_EQ(f.at(2, 3)[1], uint8_t(3 * 31 + 4 * 7 + 50 + 6 + 15 + 1));
  // actions are clipped to [-1, 1]: 0.04 * 7 * 10 - 0.5 = 2.3 -> 1
  EXPECT_FLOAT_EQ(ep.actions[9][6], 1.0f);
  EXPECT_THROW(ep.Frame(2, 0), core::Error);
  EXPECT_THROW(ep.Frame(0, 10), core::Error);
  ep.Truncate(4);
  EXPECT_EQ(ep.length(), 4);
  EXPECT_EQ(ep.images[0].size(), size_t(4 * 6 * 8 * 3));
  EXPECT_EQ(ep.phases.size(), 4u);
  EXPECT_THROW(ep.Truncate(5), core::Error);
}

TEST(EpisodeTest, AppendRejectsMismatchedObservation) {
  Episode ep = MakeEpisode(0, 2);
  core::Observation obs;
  obs.cameras.emplace_back("base", core::Image(6, 8));
  obs.cameras.emplace_back("wrist1", core::Image(5, 8));
  EXPECT_THROW(ep.Append(obs, core::Action{}, 0.0f), core::Error);
  obs.cameras.pop_back();
  EXPECT_THROW(ep.Append(obs, core::Action{}, 0.0f), core::Error);  // a camera missing
  EXPECT_EQ(ep.length(), 2);
}

TEST(EpisodeTest, WriteReadRoundTrip) {
  std::string dir = MakeTempDir("episode_rt");
  Episode ep = MakeEpisode(5, 9);
  ep.seed = 18446744073709551615ULL;
  ep.instruction =
      "put the r\xc3\xa9"
      "d cube, then wait";
  ep.info["weird"] = 0.1 + 1e-17;
  std::string path = dir + "/ep.safetensors";
  WriteEpisode(path, ep);
  Episode back = ReadEpisode(path);
  EXPECT_EQ(back.task, ep.task);
  EXPECT_EQ(back.instruction, ep.instruction);
  EXPECT_EQ(back.seed, ep.seed);
  EXPECT_EQ(back.success_once, ep.success_once);
  EXPECT_EQ(back.camera_names, ep.camera_names);
  EXPECT_EQ(back.image_height, ep.image_height);
  EXPECT_EQ(back.image_width, ep.image_width);
  EXPECT_EQ(back.images, ep.images);
  EXPECT_EQ(back.proprio, ep.proprio);
  EXPECT_EQ(back.actions, ep.actions);
  EXPECT_EQ(back.phases, ep.phases);
  EXPECT_EQ(back.rewards, ep.rewards);
  EXPECT_EQ(back.info, ep.info);  // doubles round trip exactly through "%.17g"
}

// ImageStorage::kMapped: the same episode as a read into memory, its frames a view into the
// file; the view survives the file being replaced (writers rename) and removed, Truncate keeps
// it a view, and Append first copies it into memory.
TEST(EpisodeTest, MappedFramesEqualTheCopiedOnes) {
  const std::string dir = MakeTempDir("episode_mapped");
  const std::string path = dir + "/ep.safetensors";
  const Episode ep = MakeEpisode(2, 7);
  WriteEpisode(path, ep);
  const Episode copied = ReadEpisode(path);
  Episode mapped = ReadEpisode(path, ImageStorage::kMapped);
  ASSERT_EQ(mapped.images.size(), 2u);
  EXPECT_TRUE(mapped.images[0].mapped());
  EXPECT_FALSE(copied.images[0].mapped());
  EXPECT_EQ(mapped.images, copied.images);
  EXPECT_EQ(mapped.images, ep.images);
  EXPECT_EQ(mapped.actions, copied.actions);
  EXPECT_EQ(mapped.Frame(1, 6).pixels, ep.Frame(1, 6).pixels);

  WriteEpisode(path, MakeEpisode(3, 7));  // replaced by rename: the mapping keeps the old bytes
  std::remove(path.c_str());
  EXPECT_EQ(mapped.images, ep.images);

  mapped.Truncate(5);
  EXPECT_TRUE(mapped.images[1].mapped());
  EXPECT_EQ(mapped.images[1].size(), size_t(5 * 6 * 8 * 3));
  EXPECT_EQ(mapped.Frame(1, 4).pixels, ep.Frame(1, 4).pixels);
  core::Observation obs;
  obs.instruction = ep.instruction;
  obs.cameras.emplace_back("base", ep.Frame(0, 6));
  obs.cameras.emplace_back("wrist1", ep.Frame(1, 6));
  mapped.Append(obs, ep.actions[6], ep.rewards[6]);
  EXPECT_FALSE(mapped.images[0].mapped());
  EXPECT_EQ(mapped.length(), 6);
  EXPECT_EQ(mapped.Frame(0, 5).pixels, ep.Frame(0, 6).pixels);
  EXPECT_EQ(mapped.Frame(0, 4).pixels, ep.Frame(0, 4).pixels);
}

TEST(EpisodeTest, MappingRefusesWhatIsNotAFile) {
  const std::string dir = MakeTempDir("episode_map_errors");
  try {
    core::MappedFile::Open(dir + "/missing.safetensors");
    FAIL() << "a missing file was mapped";
  } catch (const core::Error& e) {
    EXPECT_NE(std::string(e.what()).find("missing.safetensors"), std::string::npos) << e.what();
  }
  try {
    core::MappedFile::Open(dir);
    FAIL() << "a directory was mapped";
  } catch (const core::Error& e) {
    EXPECT_NE(std::string(e.what()).find("not a regular file"), std::string::npos) << e.what();
  }
  core::WriteFileAtomic(dir + "/empty", "");
  EXPECT_EQ(core::MappedFile::Open(dir + "/empty")->size(), 0u);
  try {
    ReadEpisode(dir + "/empty", ImageStorage::kMapped);
    FAIL() << "an empty file was read as an episode";
  } catch (const core::Error& e) {
    EXPECT_NE(std::string(e.what()).find("truncated file: 0 bytes"), std::string::npos)
        << e.what();
  }
}

// Camera poses: recorded per step and camera when the observations carry them, round-tripped
// through the file, kept by Truncate; a file with poses for some cameras only is refused, and
// an observation without poses cannot join an episode that records them.
TEST(EpisodeTest, CameraPosesRoundTripAndAreAllOrNothing) {
  Episode ep;
  for (int t = 0; t < 4; ++t) {
    core::Observation obs;
    obs.cameras.emplace_back("base", core::Image(4, 4));
    obs.cameras.emplace_back("wrist", core::Image(4, 4));
    for (int c = 0; c < 2; ++c) {
      core::CameraPose pose;
      pose.pos = {0.1 * t, -0.2 * c, 0.5};
      for (int i = 0; i < 9; ++i) pose.xmat[i] = 0.01 * (i + 1) + t + 10 * c;
      pose.fovy_deg = 45 + c;
      obs.camera_poses.push_back(pose);
    }
    ep.Append(obs, core::Action{}, 0.0f);
  }
  ASSERT_TRUE(ep.has_camera_poses());
  EXPECT_FLOAT_EQ(float(ep.CameraPoseAt(1, 3).pos[1]), -0.2f);
  EXPECT_FLOAT_EQ(float(ep.CameraPoseAt(1, 3).xmat[8]), 0.09f + 3 + 10);
  EXPECT_FLOAT_EQ(float(ep.CameraPoseAt(0, 2).fovy_deg), 45.0f);
  core::Observation bare;
  bare.cameras.emplace_back("base", core::Image(4, 4));
  bare.cameras.emplace_back("wrist", core::Image(4, 4));
  EXPECT_THROW(ep.Append(bare, core::Action{}, 0.0f), core::Error);
  EXPECT_EQ(ep.length(), 4);

  const std::string dir = MakeTempDir("episode_poses");
  WriteEpisode(dir + "/ep.safetensors", ep);
  Episode back = ReadEpisode(dir + "/ep.safetensors");
  EXPECT_EQ(back.camera_poses, ep.camera_poses);
  back.Truncate(2);
  EXPECT_EQ(back.camera_poses[1].size(), 2u * 13);
  EXPECT_THROW(back.CameraPoseAt(0, 2), core::Error);
  EXPECT_FALSE(MakeEpisode(0, 3).has_camera_poses());

  core::SafetensorsFile file = core::ReadSafetensors(dir + "/ep.safetensors");
  file.tensors.erase("camera_pose.wrist");
  core::WriteSafetensors(dir + "/half.safetensors", file);
  try {
    ReadEpisode(dir + "/half.safetensors");
    ADD_FAILURE() << "a file with poses for one camera of two was read";
  } catch (const core::Error& e) {
    EXPECT_NE(std::string(e.what()).find("camera_pose"), std::string::npos) << e.what();
  }
}

// Per-step object tracks: written as object_place (T, N, 3) F32 and object_visible (T, N) U8,
// read back equal, truncated with the steps, and refused when half there, misshapen, not 0/1 or
// non-finite.
TEST(EpisodeTest, ObjectTracksRoundTripAndAreCheckedOnRead) {
  Episode ep = MakeEpisode(3, 5);
  EXPECT_FALSE(ep.has_object_tracks());
  // tracks come after their step: none may be appended for a step not yet there
  Episode early;
  EXPECT_THROW(early.AppendObjects({{0, 0, 0}}, {1}), core::Error);
  Episode tracked;
  for (int t = 0; t < 5; ++t) {
    Episode one = MakeEpisode(3, 5);
    core::Observation obs;
    obs.cameras.emplace_back("base", one.Frame(0, t));
    obs.cameras.emplace_back("wrist1", one.Frame(1, t));
    tracked.Append(obs, one.actions[size_t(t)], one.rewards[size_t(t)]);
    tracked.AppendObjects({{0.1f * t, -0.2f, 0.02f}, {0.3f, 0.01f * t, 1000.0f}, {0, 0, 0.5f}},
                          {1, uint8_t(t % 2), 0});
    EXPECT_THROW(tracked.AppendObjects({{0, 0, 0}}, {1}), core::Error);  // another N
  }
  EXPECT_THROW(tracked.AppendObjects({{0, 0, 0}, {0, 0, 0}, {0, 0, 0}}, {1, 1, 1}), core::Error);
  EXPECT_THROW(tracked.AppendObjects({{0, 0, 0}}, {}), core::Error);
  ASSERT_TRUE(tracked.has_object_tracks());
  EXPECT_EQ(tracked.num_objects, 3);

  const std::string dir = MakeTempDir("episode_objects");
  const std::string path = dir + "/ep.safetensors";
  WriteEpisode(path, tracked);
  core::SafetensorsFile f = core::ReadSafetensors(path);
  EXPECT_EQ(f.at("object_place").dtype, core::DType::kF32);
  EXPECT_EQ(f.at("object_place").shape, (std::vector<int64_t>{5, 3, 3}));
  EXPECT_EQ(f.at("object_visible").dtype, core::DType::kU8);
  EXPECT_EQ(f.at("object_visible").bytes,
            (std::vector<uint8_t>{1, 0, 0, 1, 1, 0, 1, 0, 0, 1, 1, 0, 1, 0, 0}));
  Episode back = ReadEpisode(path, ImageStorage::kMapped, EpisodeCheck::kChecksum);
  EXPECT_EQ(back.num_objects, 3);
  EXPECT_EQ(back.object_places, tracked.object_places);
  EXPECT_EQ(back.object_visible, tracked.object_visible);
  EXPECT_FLOAT_EQ(back.object_places[(4 * 3 + 1) * 3 + 1], 0.04f);  // t = 4, object 1, y
  back.Truncate(2);
  EXPECT_EQ(back.object_places.size(), 2u * 3 * 3);
  EXPECT_EQ(back.object_visible.size(), 2u * 3);
  // an episode without tracks writes neither field
  WriteEpisode(dir + "/bare.safetensors", ep);
  EXPECT_FALSE(core::ReadSafetensors(dir + "/bare.safetensors").has("object_place"));
  EXPECT_FALSE(ReadEpisode(dir + "/bare.safetensors").has_object_tracks());

  const auto refused = [&](const std::string& name,
                           const std::function<void(core::SafetensorsFile*)>& corrupt,
                           const std::vector<std::string>& expect) {
    core::SafetensorsFile bad = core::ReadSafetensors(path);
    bad.metadata.erase("data_sha256");
    corrupt(&bad);
    const std::string p = dir + "/" + name + ".safetensors";
    core::WriteSafetensors(p, bad);
    try {
      ReadEpisode(p);
      ADD_FAILURE() << name << ": read";
    } catch (const core::Error& e) {
      const std::string m = e.what();
      EXPECT_NE(m.find(p), std::string::npos) << name << ": " << m;
      for (const std::string& x : expect)
        EXPECT_NE(m.find(x), std::string::npos) << name << ": '" << x << "' not in: " << m;
    }
  };
  refused("half", [](core::SafetensorsFile* b) { b->tensors.erase("object_visible"); },
          {"'object_place' without 'object_visible'"});
  refused("flag", [](core::SafetensorsFile* b) { b->tensors.at("object_visible").bytes[7] = 2; },
          {"'object_visible' is 2", "t = 2", "object 1"});
  refused("nan", [](core::SafetensorsFile* b) {
            core::TensorData& t = b->tensors.at("object_place");
            t.as<float>()[3 * 3 * 3 + 4] = std::nanf("");
          }, {"'object_place' holds a non-finite value", "t = 3"});
  refused("steps", [](core::SafetensorsFile* b) {
            std::vector<uint8_t> v(4 * 3);
            b->tensors["object_visible"] = core::MakeTensor(core::DType::kU8, {4, 3}, v.data());
          }, {"'object_visible'", "(5, 3)", "(4, 3)"});
  refused("shape", [](core::SafetensorsFile* b) {
            std::vector<float> v(5 * 3 * 2);
            b->tensors["object_place"] = core::MakeTensor(core::DType::kF32, {5, 3, 2}, v.data());
          }, {"'object_place'", "(5, *, 3)"});
}

TEST(EpisodeTest, OnDiskLayoutMatchesDocumentation) {
  std::string dir = MakeTempDir("episode_layout");
  std::string path = dir + "/ep.safetensors";
  WriteEpisode(path, MakeEpisode(1, 6));
  core::SafetensorsFile f = core::ReadSafetensors(path);
  EXPECT_EQ(f.at("image.base").dtype, core::DType::kU8);
  EXPECT_EQ(f.at("image.base").shape, (std::vector<int64_t>{6, 6, 8, 3}));
  EXPECT_EQ(f.at("image.wrist1").shape, (std::vector<int64_t>{6, 6, 8, 3}));
  EXPECT_EQ(f.at("proprio").dtype, core::DType::kF32);
  EXPECT_EQ(f.at("proprio").shape, (std::vector<int64_t>{6, 7}));
  EXPECT_EQ(f.at("action").shape, (std::vector<int64_t>{6, 7}));
  EXPECT_EQ(f.at("phase").dtype, core::DType::kU8);
  EXPECT_EQ(f.at("phase").bytes, (std::vector<uint8_t>{0, 0, 0, 1, 1, 1}));
  EXPECT_EQ(f.at("reward").shape, (std::vector<int64_t>{6}));
  EXPECT_EQ(f.tensors.size(), 6u);
  EXPECT_EQ(f.metadata.at("format"), "muvla-episode");
  EXPECT_EQ(f.metadata.at("format_version"), "1");
  EXPECT_EQ(f.metadata.at("cameras"), "base,wrist1");
  EXPECT_EQ(f.metadata.at("phase_names"), "cue,act");
  EXPECT_EQ(f.metadata.at("success_once"), "false");
  EXPECT_EQ(f.metadata.at("seed"), "1001");
  EXPECT_EQ(f.metadata.at("info.cue_steps"), "3");
  EXPECT_EQ(f.metadata.count("task"), 1u);
  EXPECT_EQ(f.metadata.count("instruction"), 1u);
  EXPECT_EQ(f.metadata.at("data_sha256").size(), 64u);
}

// Writes a valid episode, applies `corrupt` to its safetensors image and expects ReadEpisode to
// fail with a message naming the file and every string in `expect`.
void ExpectRefused(const std::string& name,
                   const std::function<void(core::SafetensorsFile*)>& corrupt,
                   const std::vector<std::string>& expect) {
  std::string dir = MakeTempDir("episode_bad");
  std::string path = dir + "/" + name + ".safetensors";
  WriteEpisode(path, MakeEpisode(2, 5));
  core::SafetensorsFile f = core::ReadSafetensors(path);
  corrupt(&f);
  core::WriteSafetensors(path, f);
  try {
    ReadEpisode(path);
    FAIL() << name << ": expected Error";
  } catch (const core::Error& e) {
    std::string m = e.what();
    EXPECT_NE(m.find(path), std::string::npos) << name << ": no path in: " << m;
    for (const std::string& s : expect) {
      EXPECT_NE(m.find(s), std::string::npos) << name << ": '" << s << "' not in: " << m;
    }
  }
}

TEST(EpisodeTest, CorruptFilesAreRefusedNamingTheField) {
  // non-finite labels and states (a NaN action once read, found by fuzz/episode_fuzz.cc)
  for (const char* field : {"action", "proprio", "reward"}) {
    ExpectRefused(std::string("nan_") + field,
                  [field](core::SafetensorsFile* f) {
                    core::TensorData& t = f->tensors.at(field);
                    t.as<float>()[t.numel() - 1] = std::nanf("");
                  },
                  {std::string("field '") + field + "' holds a non-finite value", "t = 4"});
  }
  ExpectRefused("proprio_shape",
                [](core::SafetensorsFile* f) {
                  std::vector<float> v(5 * 6);
                  f->tensors["proprio"] = core::MakeTensor(core::DType::kF32, {5, 6}, v.data());
                },
                {"'proprio'", "(5, 7)", "(5, 6)"});
  ExpectRefused("action_dtype",
                [](core::SafetensorsFile* f) {
                  std::vector<double> v(5 * 7);
                  f->tensors["action"] = core::MakeTensor(core::DType::kF64, {5, 7}, v.data());
                },
                {"'action'", "F32", "F64"});
  ExpectRefused("reward_missing", [](core::SafetensorsFile* f) { f->tensors.erase("reward"); },
                {"'reward'", "missing"});
  ExpectRefused("reward_length",
                [](core::SafetensorsFile* f) {
                  std::vector<float> v(4);
                  f->tensors["reward"] = core::MakeTensor(core::DType::kF32, {4}, v.data());
                },
                {"'reward'"});
  ExpectRefused("version", [](core::SafetensorsFile* f) { f->metadata["format_version"] = "2"; },
                {"format_version", "'2'", "regenerate"});
  ExpectRefused("format", [](core::SafetensorsFile* f) { f->metadata["format"] = "lerobot"; },
                {"'format'", "lerobot"});
  ExpectRefused("no_format", [](core::SafetensorsFile* f) { f->metadata.erase("format"); },
                {"'format'", "missing"});
  ExpectRefused("phase_index", [](core::SafetensorsFile* f) { f->tensors["phase"].bytes[3] = 9; },
                {"'phase'", "t = 3"});
  ExpectRefused(
      "image_size",
      [](core::SafetensorsFile* f) {
        std::vector<uint8_t> v(5 * 6 * 7 * 3);
        f->tensors["image.wrist1"] = core::MakeTensor(core::DType::kU8, {5, 6, 7, 3}, v.data());
      },
      {"'image.wrist1'"});
  ExpectRefused("camera_missing", [](core::SafetensorsFile* f) { f->tensors.erase("image.base"); },
                {"'image.base'", "missing"});
  ExpectRefused("camera_unlisted",
                [](core::SafetensorsFile* f) { f->metadata["cameras"] = "base"; },
                {"'image.wrist1'", "not listed"});
  ExpectRefused("seed", [](core::SafetensorsFile* f) { f->metadata["seed"] = "-4"; }, {"'seed'"});
  ExpectRefused("info", [](core::SafetensorsFile* f) { f->metadata["info.cue_steps"] = "3x"; },
                {"'info.cue_steps'"});
}

// data_sha256 is the SHA-256 of the tensors' bytes in name order; EpisodeCheck::kChecksum finds a
// flipped byte the structure check cannot (collect resumes over files a crash may have damaged).
TEST(EpisodeTest, ChecksumCoversTheRecordedBytesAndCatchesAFlippedOne) {
  const std::string dir = MakeTempDir("episode_sum");
  const std::string path = dir + "/ep.safetensors";
  WriteEpisode(path, MakeEpisode(3, 5));
  const core::SafetensorsFile f = core::ReadSafetensors(path);
  std::string concatenated;  // the reference: every tensor's bytes, names in sorted order
  for (const auto& [name, t] : f.tensors)
    concatenated.append(reinterpret_cast<const char*>(t.bytes.data()), t.bytes.size());
  EXPECT_EQ(f.metadata.at("data_sha256"), core::Sha256(concatenated));
  EXPECT_NO_THROW(ReadEpisode(path, ImageStorage::kMapped, EpisodeCheck::kChecksum));

  std::string bytes = core::ReadFile(path);
  bytes[bytes.size() - 1] ^= 0x01;  // a bit of the last tensor's data
  core::WriteFileAtomic(path, bytes);
  EXPECT_NO_THROW(ReadEpisode(path));  // the structure is intact
  try {
    ReadEpisode(path, ImageStorage::kMemory, EpisodeCheck::kChecksum);
    FAIL() << "a flipped byte passed the checksum";
  } catch (const core::Error& e) {
    EXPECT_NE(std::string(e.what()).find(path + "': the recorded data do not match their checksum"),
              std::string::npos) << e.what();
  }
  // a file from before the checksum has none, and passes on its structure
  core::SafetensorsFile old = core::ReadSafetensors(path);
  old.metadata.erase("data_sha256");
  core::WriteSafetensors(path, old);
  EXPECT_NO_THROW(ReadEpisode(path, ImageStorage::kMemory, EpisodeCheck::kChecksum));
}

TEST(EpisodeTest, TruncatedFileNamesPath) {
  std::string dir = MakeTempDir("episode_trunc");
  std::string path = dir + "/ep.safetensors";
  WriteEpisode(path, MakeEpisode(0, 4));
  std::string bytes = core::ReadFile(path);
  core::WriteFileAtomic(path, bytes.substr(0, bytes.size() - 10));
  try {
    ReadEpisode(path);
    FAIL();
  } catch (const core::Error& e) {
    EXPECT_NE(std::string(e.what()).find(path), std::string::npos) << e.what();
  }
  Episode empty;
  EXPECT_THROW(WriteEpisode(dir + "/empty.safetensors", empty), core::Error);
}

}  // namespace
}  // namespace muvla::data
