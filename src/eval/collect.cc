#include "eval/collect.h"

#include <algorithm>
#include <filesystem>

#include <nlohmann/json.hpp>

#include "core/error.h"
#include "core/files.h"
#include "core/log.h"
#include "core/progress.h"
#include "data/episode.h"
#include "eval/benchmark.h"
#include "eval/policies.h"
#include "eval/rollout.h"

namespace muvla::eval {

CollectStats CollectDemonstrations(const CollectConfig& config) {
  MUVLA_CHECK(config.episodes >= 1, "collect: --episodes {} < 1", config.episodes);
  MUVLA_CHECK(!config.out_dir.empty(), "collect: no output directory");
  const int max_attempts =
      config.max_attempts > 0 ? config.max_attempts : 4 * config.episodes + 100;
  for (const auto& [base, what] : {std::pair{kEvalSeedBase, "evaluation"},
                                   std::pair{kValidationSeedBase, "validation"}})
    MUVLA_CHECK(config.seed + uint64_t(max_attempts) <= base ||
                    config.seed >= base + kReservedSeedSpan,
                "collect: seeds {}…{} overlap the {} seeds starting at {}; pick another --seed",
                config.seed, config.seed + max_attempts, what, base);
  const std::string task_name = sim::FindTask(config.task).name;
  const std::string dir = config.out_dir + "/" + task_name;
  core::MakeDirs(dir);
  // What the files in `dir` were collected with: resuming under other settings would mix two
  // kinds of demonstration under one seed range, so it is refused.
  nlohmann::json manifest = {{"format", "muvla-collect"},
                             {"task", task_name},
                             {"noise", config.noise},
                             {"params", config.params}};
  MUVLA_CHECK(config.hold >= 0, "collect: --hold {} < 0", config.hold);
  if (config.hold > 0) manifest["hold"] = config.hold;  // absent = 0, as before the option
  const std::string manifest_path = dir + "/collect.json";
  if (core::FileExists(manifest_path)) {
    nlohmann::json have;
    try {
      have = nlohmann::json::parse(core::ReadFile(manifest_path));
    } catch (const nlohmann::json::exception& e) {
      MUVLA_FAIL("collect: {} is not valid JSON: {}", manifest_path, e.what());
    }
    MUVLA_CHECK(have == manifest,
                "collect: {} holds demonstrations collected with {}, not {}; collect into "
                "another --out", dir, have.dump(), manifest.dump());
  } else {
    MUVLA_CHECK(config.noise == 0 || core::ListFiles(dir, ".safetensors").empty(),
                "collect: {} already holds demonstrations without a collect.json (clean ones); "
                "collect the --noise {} ones into another --out", dir, config.noise);
    core::WriteFileAtomic(manifest_path, manifest.dump(2) + "\n");
  }

  CollectStats stats;
  NoisyExpertPolicy expert(config.noise);  // sigma 0: the plain expert
  core::Progress progress("collect " + task_name, config.episodes);
  double length_sum = 0;  // over the kept episodes
  RolloutConfig rc{task_name, config.params, 1};
  uint64_t seed = config.seed;
  while (stats.kept < config.episodes && stats.attempts < max_attempts) {
    ++stats.attempts;
    const std::string path = dir + "/ep_" + std::to_string(seed) + ".safetensors";
    if (core::FileExists(path)) {
      // an episode a killed run left is complete (atomic write) unless something damaged it
      // since: it is checked in full, and collected again (the expert is deterministic in the
      // seed) when it fails
      std::string problem;
      int length = 0;
      try {
        const data::Episode have =
            data::ReadEpisode(path, data::ImageStorage::kMapped, data::EpisodeCheck::kChecksum);
        MUVLA_CHECK(have.task == task_name && have.seed == seed,
                    "it holds task '{}' seed {}, not task '{}' seed {}", have.task, have.seed,
                    task_name, seed);
        length = have.length();
      } catch (const core::Error& e) {
        problem = e.what();
      }
      if (problem.empty()) {
        ++stats.kept;
        ++stats.resumed;
        length_sum += length;
        ++seed;
        continue;
      }
      LOG_WRN("collect: {} is damaged ({}); collecting seed {} again", path, problem, seed);
      std::filesystem::remove(path);
      ++stats.recollected;
    }
    data::Episode ep;
    ep.task = task_name;
    ep.seed = seed;
    int first_success = -1;
    expert.SeedEpisode(0, seed);
    RunEpisodes(
        rc, &expert, {seed},
        [&](int, int, const core::Observation& obs, const core::Action& /*executed*/,
            const sim::StepResult& r) {
          // cut at the first success, or `hold` steps after it
          if (first_success >= 0 && ep.length() >= first_success + config.hold) return;
          core::Action clipped = expert.clean(0);  // the label, not the executed action
          for (float& v : clipped) v = std::min(1.0f, std::max(-1.0f, v));
          ep.Append(obs, clipped, r.reward);
          const std::vector<sim::ObjectPlace>& places = expert.places(0);
          if (!places.empty()) {
            std::vector<std::array<float, 3>> xyz;
            std::vector<uint8_t> visible;
            for (const sim::ObjectPlace& o : places) {
              xyz.push_back({float(o.pos[0]), float(o.pos[1]), float(o.pos[2])});
              visible.push_back(o.visible ? 1 : 0);
            }
            ep.AppendObjects(xyz, visible);
          }
          if (r.success && first_success < 0) first_success = ep.length();
        },
        [&](const EpisodeRecord& r) {
          ep.success_once = r.success_once;
          ep.info = r.info;
          if (config.noise > 0) ep.info["expert_noise"] = config.noise;
          if (config.hold > 0) ep.info["expert_hold"] = config.hold;
        });
    if (first_success < 0) {
      ++stats.failed;
    } else if (ep.length() < config.min_length) {
      ++stats.too_short;
    } else {
      data::WriteEpisode(path, ep);
      ++stats.kept;
      length_sum += ep.length();
    }
    ++seed;
    if (config.progress) {
      progress.Update(stats.kept, fmt::format("failed {} short {}", stats.failed, stats.too_short));
    }
  }
  if (config.progress) progress.Finish();
  stats.next_seed = seed;
  stats.mean_length = stats.kept ? length_sum / stats.kept : 0;
  MUVLA_CHECK(stats.kept >= config.episodes,
              "collect: only {} of {} episodes kept after {} attempts ({} failed, {} too short); "
              "the expert is below the bar for {}",
              stats.kept, config.episodes, stats.attempts, stats.failed, stats.too_short,
              task_name);
  return stats;
}

}  // namespace muvla::eval
