// Test helper: DelayedCue expert episodes generated in memory (cut at the first success).
#pragma once

#include <vector>

#include "data/episode.h"
#include "sim/task.h"

namespace muvla::train {

inline std::vector<data::Episode> DelayedCueEpisodes(int count, uint64_t seed0, int image_size = 16,
                                                     int candidates = 3,
                                                     sim::TaskParams params = {}) {
  std::vector<data::Episode> out;
  params["image_size"] = image_size;
  auto task = sim::MakeTask("DelayedCue" + std::to_string(candidates) + "-v0", params);
  for (int i = 0; i < count; ++i) {
    data::Episode ep;
    ep.task = task->spec().name;
    ep.seed = seed0 + uint64_t(i);
    core::Observation obs = task->Reset(ep.seed);
    ep.instruction = task->instruction();
    while (!task->done()) {
      core::Action a = task->ExpertAction();
      sim::StepResult r = task->Step(a);
      ep.Append(obs, a, r.reward);
      obs = r.observation;
      if (r.success) break;
    }
    ep.success_once = task->success_once();
    ep.info = task->episode_info();
    out.push_back(std::move(ep));
  }
  return out;
}

}  // namespace muvla::train
