// A pool of episodes from one or more dataset directories, plus the loaders over it.
//
// EpisodicStreams (μVLA, paper App. "Episodic dataloader details"): B independent streams;
// slot b is always stream b; each stream walks one episode frame by frame, then draws a new
// episode uniformly from the pool; `is_first` is set exactly on an episode's first frame.
// Deterministic given (seed + rank). Chunks past the end repeat the last action, masked.
//
// ShuffledSteps (OFT, for the R1 reference): i.i.d. (episode, t) samples; with drop_tail the
// last H−1 steps of each episode are never chosen as t (as OFT's RLDS pipeline).
#pragma once

#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "core/rng.h"
#include "data/augment.h"
#include "data/batch.h"
#include "data/episode.h"
#include "data/stats.h"

namespace muvla::data {

class EpisodePool {
 public:
  // Loads every *.safetensors episode under each directory (recursively, sorted by path).
  // Throws Error if a directory is missing or holds no episode, naming it. The frames stay in
  // the mapped files by default (ImageStorage::kMapped): the pool then holds only the small
  // per-step fields, and two trainings on the same data share one copy in the page cache.
  static std::shared_ptr<EpisodePool> Load(const std::vector<std::string>& dirs,
                                           ImageStorage images = ImageStorage::kMapped);
  static std::shared_ptr<EpisodePool> FromEpisodes(std::vector<Episode> episodes);

  const std::vector<Episode>& episodes() const { return episodes_; }
  // Source of each episode: its file path, or "<episode i>" for FromEpisodes.
  const std::vector<std::string>& paths() const { return paths_; }
  int64_t num_steps() const;
  // Joint q01/q99 statistics over the pool; gripper_normalized selects the gripper's mask.
  NormStats ComputeStats(bool gripper_normalized, const std::string& key) const;

 private:
  std::vector<Episode> episodes_;
  std::vector<std::string> paths_;
};

struct LoaderOptions {
  int batch = 8;           // B
  int chunk = 8;           // H
  uint64_t seed = 42;
  int rank = 0;            // stream seed = DeriveSeed(seed, rank)
  ImageTransform image;    // out_size, crop, jitter
  bool augment = true;     // random crop + jitter (false: eval path)
  bool first_frame = false;
  bool drop_tail = true;   // ShuffledSteps only
  // StepBatch::weight of the samples at the episode's first move (the first step whose
  // expert action translates, |a_0..2| > 1e-6) and the step before it. 1 = uniform.
  float onset_weight = 1.0f;
  // StepBatch::goal_mask only up to that first move (t <= onset): the steps where the goal can
  // only come from perception, not from where the arm is already heading.
  bool goal_until_onset = false;
  // StepBatch::end_goal: the demonstration's own final gripper place (the tcp of its last
  // step's proprio), with end_goal_mask 1 from the step before the first move on (with
  // goal_until_onset only that step and the first move). Read from the demonstration's
  // proprio and actions alone: no simulator state (the hindsight loss, train/loss_terms.h).
  bool end_goal = false;
  // K: StepBatch::objects carries info.object<k>_* for k < K (0 = none).
  int object_slots = 0;
  // StepBatch::object_uv: where each of those objects lands in each camera's transformed image
  // (the recorded camera poses, the crop of this very sample). Needs object_slots > 0 and
  // episodes with camera poses (Error naming the first without).
  bool object_pixels = false;
  // C: StepBatch::cue carries info.target, which must lie in [0, C) (Error naming the episode
  // otherwise); 0 = none.
  int cue_classes = 0;
  // The cue class names an object slot (the goal pointer's cue): an episode's cue counts only
  // where that object's place is recorded (info.object<target>_*), so in a task mixture a
  // target that indexes something else (ShellGamePush's cup) is masked, not pointed at an
  // empty slot. Needs cue_classes <= object_slots.
  bool cue_is_object = false;
};

class Loader {
 public:
  virtual ~Loader() = default;
  virtual StepBatch Next() = 0;
  // As Next(), but fills `out` in place, reusing its buffers: once `out` has been sized by a
  // first call, later calls do not allocate (strings aside). Same sequence as Next().
  virtual void NextInto(StepBatch* out) { *out = Next(); }
  // Exact resume: the state after n calls of Next() (stream positions and RNG state).
  virtual std::string SaveState() const = 0;
  virtual void LoadState(const std::string& state) = 0;
};

std::unique_ptr<Loader> MakeEpisodicStreams(std::shared_ptr<const EpisodePool> pool,
                                            const NormStats& stats, const LoaderOptions& options);
std::unique_ptr<Loader> MakeShuffledSteps(std::shared_ptr<const EpisodePool> pool,
                                          const NormStats& stats, const LoaderOptions& options);

}  // namespace muvla::data
