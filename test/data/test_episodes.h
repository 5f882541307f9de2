// Synthetic episodes for the data tests: every value encodes (episode id, t, camera), so a
// test can tell which frame a batch slot holds.
#pragma once

#include <unistd.h>

#include <filesystem>
#include <string>

#include <gtest/gtest.h>

#include "data/episode.h"
#include "../common/temp_dir.h"

namespace muvla::data::testing {

using muvla::testing::ScratchDir;

// action[d] = 0.01 * (id + 1) * (d + 1) * (t + 1) - 0.5 (clipped to [-1, 1] by Append);
// proprio[d] = id + 0.1 * t + 0.01 * d; pixel = (id * 31 + t * 7 + cam * 50 + y * 3 + x * 5 + ch).
inline Episode MakeEpisode(int id, int length, int height = 6, int width = 8, int cameras = 2) {
  Episode ep;
  ep.task = "test_task";
  ep.seed = 1000 + uint64_t(id);
  for (int t = 0; t < length; ++t) {
    core::Observation obs;
    for (int c = 0; c < cameras; ++c) {
      core::Image img(height, width, 3);
      for (int y = 0; y < height; ++y) {
        for (int x = 0; x < width; ++x) {
          for (int ch = 0; ch < 3; ++ch) {
            img.at(y, x)[ch] = uint8_t(id * 31 + t * 7 + c * 50 + y * 3 + x * 5 + ch);
          }
        }
      }
      obs.cameras.emplace_back(c == 0 ? "base" : "wrist" + std::to_string(c), img);
    }
    for (int d = 0; d < core::kProprioDim; ++d) obs.proprio[d] = float(id + 0.1 * t + 0.01 * d);
    obs.instruction = "pick cube " + std::to_string(id);
    obs.phase = t < length / 2 ? "cue" : "act";
    core::Action a;
    for (int d = 0; d < core::kActionDim; ++d) a[d] = 0.01f * (id + 1) * (d + 1) * (t + 1) - 0.5f;
    ep.Append(obs, a, t == length - 1 ? 1.0f : 0.0f);
  }
  ep.success_once = id % 2 == 0;
  ep.info["cue_steps"] = 3;
  ep.info["target"] = 0.1 * id;
  return ep;
}

inline std::string MakeTempDir(const std::string& name) { return ScratchDir("data_" + name); }

}  // namespace muvla::data::testing
