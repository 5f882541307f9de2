// Tests for data/dataset: the episodic-stream invariants of the paper's loader (slot identity,
// is_first exactly at t = 0, determinism, rank offsets, chunk padding, exact resume), the
// shuffled OFT loader's drop_tail, pool loading and joint statistics.
#include "data/dataset.h"

#include <algorithm>
#include <filesystem>
#include <set>

#include <gtest/gtest.h>

#include "core/error.h"
#include "core/files.h"
#include "test_episodes.h"

namespace muvla::data {
namespace {

using testing::MakeEpisode;
using testing::MakeTempDir;

std::shared_ptr<EpisodePool> MakePool() {
  std::vector<Episode> eps;
  const int lengths[] = {3, 7, 12, 5, 9};
  for (int i = 0; i < 5; ++i) eps.push_back(MakeEpisode(i, lengths[i]));
  return EpisodePool::FromEpisodes(std::move(eps));
}

LoaderOptions Options(int batch = 3, int chunk = 4) {
  LoaderOptions o;
  o.batch = batch;
  o.chunk = chunk;
  o.seed = 42;
  o.image.out_size = 8;
  return o;
}

void ExpectSameBatch(const StepBatch& a, const StepBatch& b, const std::string& what) {
  EXPECT_EQ(a.episode, b.episode) << what;
  EXPECT_EQ(a.step, b.step) << what;
  EXPECT_EQ(a.is_first, b.is_first) << what;
  EXPECT_EQ(a.is_last, b.is_last) << what;
  EXPECT_EQ(a.images, b.images) << what;
  EXPECT_EQ(a.first_frame, b.first_frame) << what;
  EXPECT_EQ(a.proprio, b.proprio) << what;
  EXPECT_EQ(a.actions, b.actions) << what;
  EXPECT_EQ(a.action_mask, b.action_mask) << what;
  EXPECT_EQ(a.instructions, b.instructions) << what;
  EXPECT_EQ(a.phases, b.phases) << what;
}

TEST(EpisodicStreamsTest, SlotIdentityAndFlags) {
  auto pool = MakePool();
  NormStats stats = pool->ComputeStats(false, "test");
  auto loader = MakeEpisodicStreams(pool, stats, Options());
  std::vector<int64_t> prev_ep(3, -1);
  std::vector<int> prev_t(3, -1);
  std::vector<bool> prev_last(3, true);
  std::set<int64_t> seen;
  int starts = 0;
  for (int n = 0; n < 120; ++n) {
    StepBatch b = loader->Next();
    ASSERT_EQ(b.batch, 3);
    ASSERT_EQ(b.num_cameras, 2);
    ASSERT_EQ(b.images.size(), size_t(3 * 2 * 3 * 8 * 8));
    for (int s = 0; s < 3; ++s) {
      const int T = pool->episodes()[b.episode[s]].length();
      ASSERT_EQ(bool(b.is_first[s]), b.step[s] == 0) << "batch " << n << " slot " << s;
      ASSERT_EQ(bool(b.is_last[s]), b.step[s] == T - 1) << "batch " << n << " slot " << s;
      if (b.is_first[s]) {
        // a new episode opens only after the previous one's last step
        ASSERT_TRUE(prev_last[s]) << "batch " << n << " slot " << s;
        ++starts;
      } else {
        ASSERT_EQ(b.episode[s], prev_ep[s]) << "batch " << n << " slot " << s;
        ASSERT_EQ(b.step[s], prev_t[s] + 1) << "batch " << n << " slot " << s;
      }
      prev_ep[s] = b.episode[s];
      prev_t[s] = b.step[s];
      prev_last[s] = b.is_last[s];
      seen.insert(b.episode[s]);
      EXPECT_EQ(b.instructions[s], pool->episodes()[b.episode[s]].instruction);
      EXPECT_EQ(b.phases[s], pool->episodes()[b.episode[s]].phases[b.step[s]]);
    }
  }
  EXPECT_EQ(seen.size(), 5u) << "every episode should be drawn in 120 x 3 steps";
  EXPECT_GT(starts, 20);
}

TEST(EpisodicStreamsTest, ContentChunkPaddingAndNormalisation) {
  auto pool = MakePool();
  NormStats stats = pool->ComputeStats(false, "test");
  LoaderOptions opt = Options(2, 5);
  opt.augment = false;
  opt.first_frame = true;
  auto loader = MakeEpisodicStreams(pool, stats, opt);
  const size_t img = 3 * 8 * 8;
  int padded = 0;
  for (int n = 0; n < 40; ++n) {
    StepBatch b = loader->Next();
    ASSERT_EQ(b.first_frame.size(), 2 * img);
    for (int s = 0; s < 2; ++s) {
      const Episode& ep = pool->episodes()[b.episode[s]];
      const int t = b.step[s], T = ep.length();
      // actions: t..t+H-1, past the end the last action again with mask 0
      for (int k = 0; k < 5; ++k) {
        const int idx = std::min(t + k, T - 1);
        float expect[7];
        stats.NormalizeAction(ep.actions[idx].data(), expect);
        for (int d = 0; d < 7; ++d) {
          ASSERT_EQ(b.actions[(s * 5 + k) * 7 + d], expect[d]) << "t " << t << " k " << k;
        }
        ASSERT_EQ(b.action_mask[s * 5 + k], t + k <= T - 1 ? 1.0f : 0.0f);
        padded += t + k > T - 1;
      }
      float p[7];
      stats.NormalizeProprio(ep.proprio[t].data(), p);
      for (int d = 0; d < 7; ++d) ASSERT_EQ(b.proprio[s * 7 + d], p[d]);
      // images: every camera through the eval path; first frame = base camera, frame 0
      std::vector<float> ref(img);
      for (int c = 0; c < 2; ++c) {
        core::Image f = ep.Frame(c, t);
        TransformImage(f.pixels.data(), f.height, f.width, opt.image, nullptr, ref.data());
        ASSERT_TRUE(std::equal(ref.begin(), ref.end(), b.images.begin() + (s * 2 + c) * img));
      }
      core::Image f0 = ep.Frame(0, 0);
      TransformImage(f0.pixels.data(), f0.height, f0.width, opt.image, nullptr, ref.data());
      ASSERT_TRUE(std::equal(ref.begin(), ref.end(), b.first_frame.begin() + s * img));
    }
  }
  EXPECT_GT(padded, 0);
}

TEST(EpisodicStreamsTest, GoalMaskAndOnsetWeight) {
  // episode 0: still for t < 4, first translation at t = 4, goal visible from t = 3;
  // episode 1: moves from t = 0 and records no goal
  std::vector<Episode> eps = {MakeEpisode(0, 9), MakeEpisode(1, 6)};
  for (int t = 0; t < 4; ++t) eps[0].actions[size_t(t)] = {0, 0, 0, 0.3f, 0, 0, 1};
  eps[0].info["goal_x"] = 0.25;
  eps[0].info["goal_y"] = -0.5;
  eps[0].info["goal_z"] = 0.02;
  eps[0].info["goal_from"] = 3;
  auto pool = EpisodePool::FromEpisodes(std::move(eps));
  NormStats stats = pool->ComputeStats(false, "test");
  LoaderOptions opt = Options(2, 4);
  opt.onset_weight = 5.0f;
  auto loader = MakeEpisodicStreams(pool, stats, opt);
  int weighted = 0, visible = 0;
  for (int n = 0; n < 60; ++n) {
    StepBatch b = loader->Next();
    ASSERT_EQ(b.goal.size(), 6u);
    for (int s = 0; s < 2; ++s) {
      const int t = b.step[s];
      const std::string where = "batch " + std::to_string(n) + " slot " + std::to_string(s) +
                                " episode " + std::to_string(b.episode[s]) + " t " + std::to_string(t);
      if (b.episode[s] == 0) {
        EXPECT_EQ(b.goal[s * 3 + 0], 0.25f) << where;
        EXPECT_EQ(b.goal[s * 3 + 1], -0.5f) << where;
        EXPECT_EQ(b.goal[s * 3 + 2], 0.02f) << where;
        EXPECT_EQ(b.goal_mask[s], t >= 3 ? 1.0f : 0.0f) << where;
        EXPECT_EQ(b.weight[s], t == 3 || t == 4 ? 5.0f : 1.0f) << where;
      } else {
        EXPECT_EQ(b.goal_mask[s], 0.0f) << where;
        EXPECT_EQ(b.goal[s * 3], 0.0f) << where;
        EXPECT_EQ(b.weight[s], t == 0 ? 5.0f : 1.0f) << where;  // onset 0: no step before it
      }
      weighted += b.weight[s] > 1;
      visible += b.goal_mask[s] > 0;
    }
  }
  EXPECT_GT(weighted, 5);
  EXPECT_GT(visible, 5);
  // goal_until_onset: the goal counts only from the reveal (3) up to the first move (4)
  opt.goal_until_onset = true;
  auto until = MakeEpisodicStreams(pool, stats, opt);
  int until_visible = 0;
  for (int n = 0; n < 60; ++n) {
    StepBatch b = until->Next();
    for (int s = 0; s < 2; ++s) {
      const int t = b.step[s];
      const bool expect = b.episode[s] == 0 && (t == 3 || t == 4);
      EXPECT_EQ(b.goal_mask[s], expect ? 1.0f : 0.0f) << "episode " << b.episode[s] << " t " << t;
      until_visible += expect;
    }
  }
  EXPECT_GT(until_visible, 2);
  opt.onset_weight = -1;
  EXPECT_THROW(MakeEpisodicStreams(pool, stats, opt), core::Error);
}

// The hindsight goal: the demonstration's last tcp place, counted from the step before the
// first move (and up to that move with goal_until_onset); read from proprio and actions only.
TEST(EpisodicStreamsTest, EndGoalIsTheDemonstrationsFinalTcpFromTheDecisionOn) {
  // episode 0: still for t < 4, first move at t = 4; episode 1 moves from t = 0; episode 2
  // never moves (no decision step, mask 0 throughout)
  std::vector<Episode> eps = {MakeEpisode(0, 9), MakeEpisode(1, 6), MakeEpisode(2, 5)};
  for (int t = 0; t < 4; ++t) eps[0].actions[size_t(t)] = {0, 0, 0, 0.3f, 0, 0, 1};
  for (auto& a : eps[2].actions) a = {0, 0, 0, 0.2f, 0, 0, 1};
  std::vector<std::array<float, 3>> last;
  for (const Episode& ep : eps) last.push_back({ep.proprio.back()[0], ep.proprio.back()[1],
                                                ep.proprio.back()[2]});
  const int onset[3] = {4, 0, -1};
  auto pool = EpisodePool::FromEpisodes(std::move(eps));
  NormStats stats = pool->ComputeStats(false, "test");
  LoaderOptions opt = Options(3, 4);
  {  // off by default: no fields
    StepBatch b = MakeEpisodicStreams(pool, stats, opt)->Next();
    EXPECT_TRUE(b.end_goal.empty());
    EXPECT_TRUE(b.end_goal_mask.empty());
  }
  for (const bool until : {false, true}) {
    opt.end_goal = true;
    opt.goal_until_onset = until;
    auto loader = MakeEpisodicStreams(pool, stats, opt);
    int counted = 0, seen2 = 0;
    for (int n = 0; n < 60; ++n) {
      StepBatch b = loader->Next();
      ASSERT_EQ(b.end_goal.size(), 9u);
      ASSERT_EQ(b.end_goal_mask.size(), 3u);
      for (int s = 0; s < 3; ++s) {
        const int e = int(b.episode[s]), t = b.step[s];
        const std::string where = "until_onset " + std::to_string(until) + " episode " +
                                  std::to_string(e) + " t " + std::to_string(t);
        for (int d = 0; d < 3; ++d) EXPECT_EQ(b.end_goal[s * 3 + d], last[e][d]) << where;
        const bool expect = onset[e] >= 0 && t >= onset[e] - 1 && (!until || t <= onset[e]);
        EXPECT_EQ(b.end_goal_mask[s], expect ? 1.0f : 0.0f) << where;
        counted += expect;
        seen2 += e == 2;
      }
    }
    EXPECT_GT(counted, 5);
    EXPECT_GT(seen2, 5);
  }
}

TEST(EpisodicStreamsTest, ObjectPlacesByIdentity) {
  // episode 0 records objects 0 and 1 (visible from t = 2); episode 1 records none
  std::vector<Episode> eps = {MakeEpisode(0, 7), MakeEpisode(1, 5)};
  eps[0].info["goal_from"] = 2;
  for (int k = 0; k < 2; ++k) {
    const std::string p = "object" + std::to_string(k) + "_";
    eps[0].info[p + "x"] = 0.1 * (k + 1);
    eps[0].info[p + "y"] = -0.2 * (k + 1);
    eps[0].info[p + "z"] = 0.02;
  }
  auto pool = EpisodePool::FromEpisodes(std::move(eps));
  NormStats stats = pool->ComputeStats(false, "test");
  LoaderOptions opt = Options(2, 4);
  StepBatch none = MakeEpisodicStreams(pool, stats, opt)->Next();
  EXPECT_TRUE(none.objects.empty() && none.objects_mask.empty()) << "K = 0 fills no objects";
  opt.object_slots = 3;  // one more slot than the episode has
  auto loader = MakeEpisodicStreams(pool, stats, opt);
  int visible = 0;
  for (int n = 0; n < 40; ++n) {
    StepBatch b = loader->Next();
    ASSERT_EQ(b.objects.size(), 18u);
    ASSERT_EQ(b.objects_mask.size(), 6u);
    for (int s = 0; s < 2; ++s) {
      const int t = b.step[s];
      for (int k = 0; k < 3; ++k) {
        const size_t i = size_t(s) * 3 + k;
        const std::string where = "batch " + std::to_string(n) + " slot " + std::to_string(s) +
                                  " episode " + std::to_string(b.episode[s]) + " t " +
                                  std::to_string(t) + " object " + std::to_string(k);
        const bool known = b.episode[s] == 0 && k < 2;
        EXPECT_EQ(b.objects_mask[i], known && t >= 2 ? 1.0f : 0.0f) << where;
        const bool shown = known && t >= 2;  // a masked place is zeros
        EXPECT_EQ(b.objects[i * 3 + 0], shown ? float(0.1 * (k + 1)) : 0.0f) << where;
        EXPECT_EQ(b.objects[i * 3 + 1], shown ? float(-0.2 * (k + 1)) : 0.0f) << where;
        visible += b.objects_mask[i] > 0;
      }
    }
  }
  EXPECT_GT(visible, 10);
  opt.object_slots = -1;
  EXPECT_THROW(MakeEpisodicStreams(pool, stats, opt), core::Error);
}

// Per-step object tracks (Episode::AppendObjects, what `muvla collect` records) give the object
// places of an episode without static info.object<k>_* (the non-cue tasks): the place of step t,
// masked where the track says hidden, slots past the episode's N unknown; and they project
// through the step's camera pose. An episode with static places keeps them (the Remember*
// episodes: what the released recall runs trained on). Episode 0 tracks two objects, object 0
// moving 1 cm in x per step and hidden at odd t, object 1 always visible. Episode 1 has the same
// tracks and static places too (object 1 at 0.5 from t = 3), which win.
TEST(EpisodicStreamsTest, PerStepObjectTracksWhereNoStaticPlacesAre) {
  const int T = 6;
  Episode tracked = MakeEpisode(0, T, 8, 8);
  tracked.camera_poses.assign(2, {});
  for (int t = 0; t < T; ++t) {
    const float down[13] = {0, 0, 1, 1, 0, 0, 0, 1, 0, 0, 0, 1, 90};
    for (int c = 0; c < 2; ++c)
      tracked.camera_poses[size_t(c)].insert(tracked.camera_poses[size_t(c)].end(), down, down + 13);
    tracked.object_places.insert(tracked.object_places.end(),
                                 {0.1f + 0.01f * t, 0.2f, 0.02f, -0.3f, 0.05f, 0.02f});
    tracked.object_visible.insert(tracked.object_visible.end(), {uint8_t(t % 2 == 0), 1});
  }
  tracked.num_objects = 2;
  Episode plain = MakeEpisode(1, T, 8, 8);
  plain.camera_poses = tracked.camera_poses;
  plain.num_objects = tracked.num_objects;
  plain.object_places = tracked.object_places;
  plain.object_visible = tracked.object_visible;
  plain.info["goal_from"] = 3;
  for (const char* c : {"x", "y", "z"}) plain.info[std::string("object1_") + c] = 0.5;
  auto pool = EpisodePool::FromEpisodes({tracked, plain});
  NormStats stats = pool->ComputeStats(false, "test");
  LoaderOptions opt = Options(2, 2);
  opt.augment = false;
  opt.image.crop = false;
  opt.object_slots = 3;
  opt.object_pixels = true;
  auto loader = MakeEpisodicStreams(pool, stats, opt);
  int checked = 0;
  for (int n = 0; n < 3 * T; ++n) {
    StepBatch b = loader->Next();
    for (int s = 0; s < 2; ++s) {
      const int t = b.step[s];
      const std::string where = "episode " + std::to_string(b.episode[s]) + " t " + std::to_string(t);
      const float* o = b.objects.data() + size_t(s) * 3 * 3;
      const float* m = b.objects_mask.data() + size_t(s) * 3;
      const float* uv = b.object_uv.data() + size_t(s) * 3 * 2 * 2;  // (slot, camera, uv)
      if (b.episode[s] == 0) {
        EXPECT_EQ(m[0], t % 2 == 0 ? 1.0f : 0.0f) << where;
        EXPECT_EQ(o[0], t % 2 == 0 ? 0.1f + 0.01f * t : 0.0f) << where;
        EXPECT_EQ(m[1], 1.0f) << where;
        EXPECT_EQ(o[3], -0.3f) << where;
        EXPECT_EQ(o[4], 0.05f) << where;
        EXPECT_EQ(m[2], 0.0f) << where << ": slot 2 is past the tracked objects";
        EXPECT_EQ(o[6], 0.0f) << where;
        // object 1 straight below a camera at height 1 looking down: u = x / 0.98, v = -y / 0.98
        EXPECT_EQ(b.object_uv_mask[size_t(s) * 6 + 2], 1.0f) << where;
        EXPECT_NEAR(uv[4], -0.3 / 0.98, 1e-5) << where;
        EXPECT_NEAR(uv[5], -0.05 / 0.98, 1e-5) << where;
        EXPECT_EQ(b.object_uv_mask[size_t(s) * 6 + 0], t % 2 == 0 ? 1.0f : 0.0f) << where;
        if (t % 2 == 0) {
          EXPECT_NEAR(uv[0], (0.1 + 0.01 * t) / 0.98, 1e-5) << where;
        }
      } else {
        EXPECT_EQ(m[0] + m[2], 0.0f) << where;
        EXPECT_EQ(m[1], t >= 3 ? 1.0f : 0.0f) << where;
        EXPECT_EQ(o[3], t >= 3 ? 0.5f : 0.0f) << where;
      }
      ++checked;
    }
  }
  EXPECT_EQ(checked, 6 * T);
}

// LoaderOptions::cue_classes: info.target at every step of its episode (mask 1), class 0 and
// mask 0 for an episode without one; a target outside [0, C) or not whole is refused, naming
// the episode.
TEST(EpisodicStreamsTest, CueClassAtEveryStep) {
  std::vector<Episode> eps = {MakeEpisode(0, 7), MakeEpisode(1, 5), MakeEpisode(2, 4)};
  eps[0].info["target"] = 2;
  eps[1].info.erase("target");
  eps[2].info["target"] = 0;
  auto pool = EpisodePool::FromEpisodes(eps);
  NormStats stats = pool->ComputeStats(false, "test");
  LoaderOptions opt = Options(2, 4);
  StepBatch none = MakeEpisodicStreams(pool, stats, opt)->Next();
  EXPECT_TRUE(none.cue.empty() && none.cue_mask.empty()) << "C = 0 fills no cue";
  opt.cue_classes = 3;
  auto loader = MakeEpisodicStreams(pool, stats, opt);
  int seen[3] = {0, 0, 0};
  for (int n = 0; n < 40; ++n) {
    StepBatch b = loader->Next();
    ASSERT_EQ(b.cue.size(), 2u);
    ASSERT_EQ(b.cue_mask.size(), 2u);
    for (int s = 0; s < 2; ++s) {
      const int64_t e = b.episode[s];
      const std::string where = "batch " + std::to_string(n) + " slot " + std::to_string(s) +
                                " episode " + std::to_string(e) + " t " + std::to_string(b.step[s]);
      EXPECT_EQ(b.cue[s], e == 0 ? 2 : 0) << where;
      EXPECT_EQ(b.cue_mask[s], e == 1 ? 0.0f : 1.0f) << where;
      ++seen[e];
    }
  }
  EXPECT_TRUE(seen[0] > 0 && seen[1] > 0 && seen[2] > 0);
  for (double bad : {3.0, -1.0, 0.5}) {
    std::vector<Episode> b = eps;
    b[1].info["target"] = bad;
    try {
      MakeEpisodicStreams(EpisodePool::FromEpisodes(b), stats, opt);
      ADD_FAILURE() << "target " << bad << " was accepted";
    } catch (const core::Error& e) {
      EXPECT_NE(std::string(e.what()).find("<episode 1>"), std::string::npos) << e.what();
    }
  }
  opt.cue_classes = -1;
  EXPECT_THROW(MakeEpisodicStreams(pool, stats, opt), core::Error);

  // cue_is_object: the cue counts only where the target's object place is recorded (episode 0
  // records object 2, episode 2 records no object 0: its cue is masked)
  eps[0].info["object2_x"] = 0.1;
  eps[0].info["object2_y"] = 0.2;
  eps[0].info["object2_z"] = 0.3;
  auto objects = EpisodePool::FromEpisodes(eps);
  opt.cue_classes = 3;
  opt.object_slots = 3;
  opt.cue_is_object = true;
  auto pointer = MakeEpisodicStreams(objects, stats, opt);
  for (int n = 0; n < 40; ++n) {
    StepBatch b = pointer->Next();
    for (int s = 0; s < 2; ++s) {
      const int64_t e = b.episode[s];
      EXPECT_EQ(b.cue_mask[s], e == 0 ? 1.0f : 0.0f) << "batch " << n << " episode " << e;
      if (e == 0) {
        EXPECT_EQ(b.cue[s], 2) << "batch " << n;
      }
    }
  }
  opt.object_slots = 2;  // more cue classes than slots
  EXPECT_THROW(MakeEpisodicStreams(objects, stats, opt), core::Error);
}

// LoaderOptions::object_pixels: each object's place through the step's recorded camera pose.
// Camera 0 looks straight down from 1 m and slides 1 cm in x per step (fovy 90: u = Δx / depth,
// v = −Δy / depth); camera 1 looks up, so every object is behind it. Object 0 is in view,
// object 1 outside the frame, object 2 is not recorded. Without crop and at the source size
// the transform is the identity, so the expected (u, v) is exact; the eval centre crop scales
// them by 1 / sqrt(0.9) about the centre.
TEST(EpisodicStreamsTest, ObjectPixelsProjectThroughTheStepsCameraPose) {
  const int T = 6;
  Episode ep = MakeEpisode(0, T, 8, 8);
  ep.info["goal_from"] = 2;
  const double places[2][3] = {{0.3, -0.2, 0.02}, {1.5, 0.0, 0.02}};
  for (int k = 0; k < 2; ++k) {
    const std::string p = "object" + std::to_string(k) + "_";
    ep.info[p + "x"] = places[k][0];
    ep.info[p + "y"] = places[k][1];
    ep.info[p + "z"] = places[k][2];
  }
  ep.camera_poses.assign(2, {});
  for (int t = 0; t < T; ++t) {
    const float down[13] = {0.01f * t, 0, 1, 1, 0, 0, 0, 1, 0, 0, 0, 1, 90};
    const float up[13] = {0, 0, 1, 1, 0, 0, 0, -1, 0, 0, 0, -1, 90};
    ep.camera_poses[0].insert(ep.camera_poses[0].end(), down, down + 13);
    ep.camera_poses[1].insert(ep.camera_poses[1].end(), up, up + 13);
  }
  auto pool = EpisodePool::FromEpisodes({ep});
  NormStats stats = pool->ComputeStats(false, "test");
  for (bool crop : {false, true}) {
    LoaderOptions opt = Options(1, 2);
    opt.augment = false;
    opt.image.crop = crop;
    opt.object_slots = 3;
    opt.object_pixels = true;
    auto loader = MakeEpisodicStreams(pool, stats, opt);
    const double scale = crop ? 1.0 / 0.9486832980505138 : 1.0;
    const double tol = crop ? 0.02 : 1e-5;
    for (int n = 0; n < T; ++n) {
      StepBatch b = loader->Next();
      const int t = b.step[0];
      ASSERT_EQ(b.object_uv.size(), 3u * 2 * 2);
      ASSERT_EQ(b.object_uv_mask.size(), 3u * 2);
      const std::string where = std::string(crop ? "crop" : "no crop") + " t " + std::to_string(t);
      // object 0 in camera 0: index (k 0, camera 0)
      EXPECT_EQ(b.object_uv_mask[0], t >= 2 ? 1.0f : 0.0f) << where;
      if (t >= 2) {
        EXPECT_NEAR(b.object_uv[0], (0.3 - 0.01 * t) / 0.98 * scale, tol) << where;
        EXPECT_NEAR(b.object_uv[1], 0.2 / 0.98 * scale, tol) << where;
      }
      EXPECT_EQ(b.object_uv_mask[1], 0.0f) << where << ": object 0 is behind camera 1";
      EXPECT_EQ(b.object_uv_mask[2], 0.0f) << where << ": object 1 is outside the frame";
      EXPECT_EQ(b.object_uv_mask[3], 0.0f) << where;
      EXPECT_EQ(b.object_uv_mask[4] + b.object_uv_mask[5], 0.0f) << where << ": object 2 unknown";
    }
  }
  LoaderOptions opt = Options(1, 2);
  opt.object_pixels = true;
  EXPECT_THROW(MakeEpisodicStreams(pool, stats, opt), core::Error) << "needs object_slots";
  opt.object_slots = 1;
  auto bare = EpisodePool::FromEpisodes({MakeEpisode(0, T, 8, 8)});
  try {
    MakeEpisodicStreams(bare, stats, opt);
    ADD_FAILURE() << "episodes without camera poses were accepted";
  } catch (const core::Error& e) {
    EXPECT_NE(std::string(e.what()).find("<episode 0>"), std::string::npos) << e.what();
  }
}

TEST(EpisodicStreamsTest, AugmentedFirstFrameIsFixedPerEpisode) {
  auto pool = MakePool();
  LoaderOptions opt = Options(2, 2);
  opt.first_frame = true;
  auto loader = MakeEpisodicStreams(pool, pool->ComputeStats(false, "k"), opt);
  const size_t img = 3 * 8 * 8;
  std::vector<std::vector<float>> cached(2);
  for (int n = 0; n < 30; ++n) {
    StepBatch b = loader->Next();
    for (int s = 0; s < 2; ++s) {
      std::vector<float> ff(b.first_frame.begin() + s * img, b.first_frame.begin() + (s + 1) * img);
      if (b.is_first[s]) {
        cached[s] = ff;
      } else {
        ASSERT_EQ(ff, cached[s]) << "first frame changed within an episode";
      }
    }
  }
}

TEST(EpisodicStreamsTest, DeterministicAndRankOffsets) {
  auto pool = MakePool();
  NormStats stats = pool->ComputeStats(false, "test");
  LoaderOptions opt = Options();
  opt.first_frame = true;
  auto a = MakeEpisodicStreams(pool, stats, opt);
  auto b = MakeEpisodicStreams(pool, stats, opt);
  LoaderOptions r1 = opt;
  r1.rank = 1;
  auto c = MakeEpisodicStreams(pool, stats, r1);
  auto d = MakeEpisodicStreams(pool, stats, r1);
  std::vector<int64_t> order0, order1;
  bool images_differ = false;
  for (int n = 0; n < 40; ++n) {
    StepBatch x = a->Next(), y = b->Next(), z = c->Next(), w = d->Next();
    ExpectSameBatch(x, y, "same seed, batch " + std::to_string(n));
    ExpectSameBatch(z, w, "rank 1, batch " + std::to_string(n));
    if (HasFailure()) return;
    order0.insert(order0.end(), x.episode.begin(), x.episode.end());
    order1.insert(order1.end(), z.episode.begin(), z.episode.end());
    images_differ |= x.images != z.images;
  }
  EXPECT_NE(order0, order1) << "rank 1 should see a different episode order";
  EXPECT_TRUE(images_differ);
}

TEST(EpisodicStreamsTest, SaveLoadStateResumesBitExactly) {
  auto pool = MakePool();
  NormStats stats = pool->ComputeStats(false, "test");
  LoaderOptions opt = Options();
  opt.first_frame = true;
  auto a = MakeEpisodicStreams(pool, stats, opt);
  for (int n = 0; n < 17; ++n) a->Next();
  std::string state = a->SaveState();
  std::vector<StepBatch> expect;
  for (int n = 0; n < 25; ++n) expect.push_back(a->Next());

  auto b = MakeEpisodicStreams(pool, stats, opt);
  b->Next();  // a different position first: LoadState must overwrite it entirely
  b->LoadState(state);
  EXPECT_EQ(b->SaveState(), state);
  for (int n = 0; n < 25; ++n)
    ExpectSameBatch(b->Next(), expect[n], "resumed batch " + std::to_string(n));

  // a state from a differently configured loader is refused with both settings named
  LoaderOptions other = opt;
  other.batch = 4;
  auto c = MakeEpisodicStreams(pool, stats, other);
  try {
    c->LoadState(state);
    FAIL() << "expected Error";
  } catch (const core::Error& e) {
    EXPECT_NE(std::string(e.what()).find("batch 3"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("batch 4"), std::string::npos) << e.what();
  }
  EXPECT_THROW(b->LoadState("garbage"), core::Error);
  auto shuffled = MakeShuffledSteps(pool, stats, opt);
  EXPECT_THROW(shuffled->LoadState(state), core::Error);
}

TEST(EpisodicStreamsTest, RejectsBadOptions) {
  auto pool = MakePool();
  NormStats stats = pool->ComputeStats(false, "test");
  LoaderOptions bad = Options();
  bad.batch = 0;
  EXPECT_THROW(MakeEpisodicStreams(pool, stats, bad), core::Error);
  NormStats empty;
  EXPECT_THROW(MakeEpisodicStreams(pool, empty, Options()), core::Error);
}

TEST(ShuffledStepsTest, DropTailAndDeterminism) {
  auto pool = MakePool();  // lengths 3, 7, 12, 5, 9
  NormStats stats = pool->ComputeStats(false, "test");
  LoaderOptions opt = Options(4, 4);
  opt.augment = false;
  auto a = MakeShuffledSteps(pool, stats, opt);
  auto b = MakeShuffledSteps(pool, stats, opt);
  std::set<int64_t> episodes;
  for (int n = 0; n < 200; ++n) {
    StepBatch x = a->Next();
    ExpectSameBatch(x, b->Next(), "shuffled batch " + std::to_string(n));
    for (int s = 0; s < 4; ++s) {
      const int T = pool->episodes()[x.episode[s]].length();
      ASSERT_LE(x.step[s], T - 4) << "drop_tail: t must leave a full chunk";
      for (int k = 0; k < 4; ++k) ASSERT_EQ(x.action_mask[s * 4 + k], 1.0f);
      episodes.insert(x.episode[s]);
    }
  }
  // episode 0 (T = 3 < H = 4) has T - (H - 1) = 0 eligible steps, so drop_tail never picks it
  EXPECT_EQ(episodes, (std::set<int64_t>{1, 2, 3, 4}));
  opt.drop_tail = false;
  auto c = MakeShuffledSteps(pool, stats, opt);
  bool tail_seen = false, padded = false;
  for (int n = 0; n < 200; ++n) {
    StepBatch x = c->Next();
    for (int s = 0; s < 4; ++s) {
      tail_seen |= x.step[s] > pool->episodes()[x.episode[s]].length() - 4;
      padded |= x.action_mask[s * 4 + 3] == 0.0f;
    }
  }
  EXPECT_TRUE(tail_seen);
  EXPECT_TRUE(padded);

  // resume
  std::string state = a->SaveState();
  StepBatch next = a->Next();
  b->Next();
  b->Next();
  b->LoadState(state);
  ExpectSameBatch(b->Next(), next, "shuffled resume");
}

TEST(ShuffledStepsTest, NoEligibleStep) {
  std::vector<Episode> eps = {MakeEpisode(0, 2), MakeEpisode(1, 3)};
  auto pool = EpisodePool::FromEpisodes(std::move(eps));
  LoaderOptions opt = Options(2, 8);
  EXPECT_THROW(MakeShuffledSteps(pool, pool->ComputeStats(false, "k"), opt), core::Error);
  opt.drop_tail = false;
  EXPECT_NO_THROW(MakeShuffledSteps(pool, pool->ComputeStats(false, "k"), opt));
}

TEST(EpisodePoolTest, LoadRecursiveSortedAndErrors) {
  std::string dir = MakeTempDir("pool");
  core::MakeDirs(dir + "/b/nested");
  core::MakeDirs(dir + "/empty");
  WriteEpisode(dir + "/b/nested/ep_2.safetensors", MakeEpisode(2, 4));
  WriteEpisode(dir + "/a_ep_0.safetensors", MakeEpisode(0, 3));
  WriteEpisode(dir + "/b/ep_1.safetensors", MakeEpisode(1, 5));
  core::WriteFileAtomic(dir + "/notes.txt", std::string("ignored"));
  auto pool = EpisodePool::Load({dir});
  ASSERT_EQ(pool->episodes().size(), 3u);
  EXPECT_EQ(pool->paths()[0], dir + "/a_ep_0.safetensors");
  EXPECT_EQ(pool->paths()[1], dir + "/b/ep_1.safetensors");
  EXPECT_EQ(pool->paths()[2], dir + "/b/nested/ep_2.safetensors");
  EXPECT_EQ(pool->episodes()[2].seed, 1002u);
  EXPECT_EQ(pool->num_steps(), 12);
  // the frames stay in the mapped files by default; the batches equal those of a pool in memory
  EXPECT_TRUE(pool->episodes()[1].images[0].mapped());
  auto in_memory = EpisodePool::Load({dir}, ImageStorage::kMemory);
  EXPECT_FALSE(in_memory->episodes()[1].images[0].mapped());
  const NormStats stats = pool->ComputeStats(false, "test");
  auto mapped_loader = MakeEpisodicStreams(pool, stats, Options());
  auto memory_loader = MakeEpisodicStreams(in_memory, stats, Options());
  for (int n = 0; n < 30; ++n) {
    ExpectSameBatch(mapped_loader->Next(), memory_loader->Next(), "batch " + std::to_string(n));
  }

  auto error_of = [](const std::vector<std::string>& dirs) {
    try {
      EpisodePool::Load(dirs);
    } catch (const core::Error& e) {
      return std::string(e.what());
    }
    return std::string();
  };
  std::string m = error_of({dir + "/missing"});
  EXPECT_NE(m.find(dir + "/missing"), std::string::npos) << m;
  m = error_of({dir + "/empty"});
  EXPECT_NE(m.find("no *.safetensors"), std::string::npos) << m;

  // an episode with other cameras does not join the pool
  WriteEpisode(dir + "/empty/one_cam.safetensors", MakeEpisode(3, 3, 6, 8, 1));
  m = error_of({dir});
  EXPECT_NE(m.find("one_cam.safetensors"), std::string::npos) << m;
}

TEST(EpisodePoolTest, JointStatisticsAndGripperMask) {
  auto pool = MakePool();
  NormStats s = pool->ComputeStats(false, "muvla_combined");
  EXPECT_EQ(s.key, "muvla_combined");
  EXPECT_EQ(s.num_transitions, 3 + 7 + 12 + 5 + 9);
  EXPECT_EQ(s.num_trajectories, 5);
  EXPECT_EQ(s.action.mask, (std::vector<bool>{true, true, true, true, true, true, false}));
  EXPECT_EQ(s.proprio.mask, std::vector<bool>(7, true));
  // proprio dim 0 = id + 0.1 t: min over the pool is 0 (episode 0, t 0), max 4 + 0.8
  EXPECT_FLOAT_EQ(s.proprio.min[0], 0.0f);
  EXPECT_FLOAT_EQ(s.proprio.max[0], 4.8f);
  NormStats g = pool->ComputeStats(true, "x");
  EXPECT_TRUE(g.action.mask[6]);
}

}  // namespace
}  // namespace muvla::data

namespace muvla::data {
namespace {

TEST(EpisodicStreamsTest, NextIntoMatchesNextAndReusesBuffers) {
  auto pool = MakePool();
  NormStats stats = pool->ComputeStats(false, "test");
  LoaderOptions opt = Options();
  opt.first_frame = true;
  for (int kind = 0; kind < 2; ++kind) {
    auto a = kind ? MakeShuffledSteps(pool, stats, opt) : MakeEpisodicStreams(pool, stats, opt);
    auto b = kind ? MakeShuffledSteps(pool, stats, opt) : MakeEpisodicStreams(pool, stats, opt);
    StepBatch into;
    b->NextInto(&into);
    ExpectSameBatch(a->Next(), into, "first");
    const float* images = into.images.data();
    const float* actions = into.actions.data();
    for (int n = 0; n < 10; ++n) {
      b->NextInto(&into);
      ExpectSameBatch(a->Next(), into, "NextInto " + std::to_string(n));
    }
    EXPECT_EQ(into.images.data(), images) << "image buffer was reallocated";
    EXPECT_EQ(into.actions.data(), actions) << "action buffer was reallocated";
  }
}

}  // namespace
}  // namespace muvla::data
