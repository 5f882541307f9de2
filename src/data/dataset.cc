// Episode pool and the two loaders over it.
//
// EpisodicStreams: slot b owns stream b with its own Rng, seeded
// DeriveSeed(DeriveSeed(seed, rank), b). When a stream needs an episode it draws, from its Rng,
// the episode index (uniform) and a 64-bit seed for that episode's first-frame augmentation;
// the frame-by-frame augmentation draws come from the same Rng. The complete loader state is
// therefore (episode, t, first-frame seed, Rng state) per slot, which SaveState writes as text.
//
// ShuffledSteps: one Rng seeded DeriveSeed(seed, rank); each sample is uniform over every
// eligible (episode, t) pair (with drop_tail, t <= T - H), as OFT's frame-level shuffle.
#include "data/dataset.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <filesystem>
#include <sstream>

#include <fmt/format.h>

#include "core/error.h"
#include "core/files.h"

namespace muvla::data {

namespace {

constexpr const char* kStreamsStateMagic = "muvla-episodic-streams";
constexpr const char* kShuffledStateMagic = "muvla-shuffled-steps";
constexpr int kStateVersion = 1;

// Checks that every episode has the cameras and image size layout of episode 0.
void CheckPoolConsistent(const std::vector<Episode>& episodes,
                         const std::vector<std::string>& paths) {
  for (size_t i = 0; i < episodes.size(); ++i) {
    const Episode& ep = episodes[i];
    MUVLA_CHECK(ep.length() > 0, "episode pool: '{}' has no steps", paths[i]);
    MUVLA_CHECK(int(ep.proprio.size()) == ep.length() && int(ep.phases.size()) == ep.length() &&
                    ep.images.size() == ep.camera_names.size(),
                "episode pool: '{}' has inconsistent per-step fields", paths[i]);
    for (const auto& cam : ep.images) {
      MUVLA_CHECK(cam.size() == size_t(ep.length()) * ep.image_height * ep.image_width * 3,
                  "episode pool: '{}' has {} image bytes per camera, expected T*H*W*3", paths[i],
                  cam.size());
    }
    MUVLA_CHECK(ep.camera_names == episodes[0].camera_names,
                "episode pool: '{}' has cameras "
                "[{}], but '{}' has [{}]; all episodes of a pool must share cameras",
                paths[i], fmt::join(ep.camera_names, ", "), paths[0],
                fmt::join(episodes[0].camera_names, ", "));
  }
}

// Shared by both loaders: validation and filling one slot of a StepBatch.
class SlotFiller {
 public:
  SlotFiller(std::shared_ptr<const EpisodePool> pool, const NormStats& stats,
             const LoaderOptions& options)
      : pool_(std::move(pool)), stats_(stats), options_(options) {
    MUVLA_CHECK(pool_ != nullptr && !pool_->episodes().empty(),
                "loader: the episode pool is "
                "empty");
    MUVLA_CHECK(options_.batch >= 1, "loader: batch {} must be >= 1", options_.batch);
    MUVLA_CHECK(options_.chunk >= 1, "loader: chunk {} must be >= 1", options_.chunk);
    MUVLA_CHECK(options_.image.out_size >= 1, "loader: image out_size {} must be >= 1",
                options_.image.out_size);
    num_cameras_ = int(pool_->episodes()[0].camera_names.size());
    MUVLA_CHECK(!options_.first_frame || num_cameras_ > 0,
                "loader: first_frame needs a camera, "
                "but the episodes have none");
    // fails early, naming the field, if the statistics do not have 7 dims
    float zero[core::kActionDim] = {}, tmp[core::kActionDim];
    stats_.NormalizeAction(zero, tmp);
    stats_.NormalizeProprio(zero, tmp);
    MUVLA_CHECK(options_.object_slots >= 0, "loader: object_slots {} must be >= 0",
                options_.object_slots);
    MUVLA_CHECK(!options_.object_pixels || options_.object_slots > 0,
                "loader: object_pixels needs object_slots > 0");
    for (size_t e = 0; options_.object_pixels && e < pool_->episodes().size(); ++e)
      MUVLA_CHECK(pool_->episodes()[e].has_camera_poses(),
                  "loader: object_pixels needs camera poses, but episode '{}' has none (recollect "
                  "it with this build's `muvla collect`)", pool_->paths()[e]);
    MUVLA_CHECK(options_.cue_classes >= 0, "loader: cue_classes {} must be >= 0",
                options_.cue_classes);
    MUVLA_CHECK(!options_.cue_is_object || options_.cue_classes <= options_.object_slots,
                "loader: cue_is_object needs cue_classes {} <= object_slots {}",
                options_.cue_classes, options_.object_slots);
    MUVLA_CHECK(std::isfinite(options_.onset_weight) && options_.onset_weight >= 0,
                "loader: onset_weight {} must be finite and >= 0", options_.onset_weight);
    for (const Episode& ep : pool_->episodes()) {
      EpisodeGoal g;
      for (int t = 0; t < ep.length() && g.onset < 0; ++t) {
        const core::Action& a = ep.actions[size_t(t)];
        if (std::abs(a[0]) > 1e-6f || std::abs(a[1]) > 1e-6f || std::abs(a[2]) > 1e-6f) g.onset = t;
      }
      g.has_goal = InfoPoint(ep.info, "goal_", &g.goal);
      if (ep.length() > 0) std::copy_n(ep.proprio.back().begin(), 3, g.end.begin());
      const auto from = ep.info.find("goal_from");
      if (from != ep.info.end()) g.from = from->second;
      const auto target = ep.info.find("target");
      if (options_.cue_classes > 0 && target != ep.info.end()) {
        const double cue = target->second;
        MUVLA_CHECK(cue == std::floor(cue) && cue >= 0 && cue < options_.cue_classes,
                    "loader: episode '{}' has info.target = {}, not a class in [0, {}) "
                    "(cue_classes)", pool_->paths()[goals_.size()], cue, options_.cue_classes);
        g.cue = int(cue);
      }
      for (int k = 0; k < options_.object_slots; ++k) {
        g.objects.emplace_back();
        g.object_known.push_back(InfoPoint(ep.info, "object" + std::to_string(k) + "_", &g.objects.back()));
      }
      // the static places when the episode records any (the Remember* families: what the
      // released recall runs trained on), else its per-step tracks
      g.tracks = ep.has_object_tracks() &&
                 std::none_of(g.object_known.begin(), g.object_known.end(), [](bool b) { return b; });
      // the pointer's class is an object slot: one the episode knows
      if (options_.cue_is_object && g.cue >= 0 &&
          !(g.tracks ? g.cue < ep.num_objects : g.object_known[size_t(g.cue)]))
        g.cue = -1;
      goals_.push_back(g);
    }
  }

  const Episode& episode(int64_t e) const { return pool_->episodes()[size_t(e)]; }
  int64_t num_episodes() const { return int64_t(pool_->episodes().size()); }
  size_t image_floats() const {
    return 3 * size_t(options_.image.out_size) * options_.image.out_size;
  }
  const LoaderOptions& options() const { return options_; }

  void Prepare(StepBatch* batch) const {
    const int B = options_.batch, H = options_.chunk;
    batch->batch = B;
    batch->num_cameras = num_cameras_;
    batch->image_size = options_.image.out_size;
    batch->chunk = H;
    batch->images.resize(size_t(B) * num_cameras_ * image_floats());
    batch->first_frame.resize(options_.first_frame ? size_t(B) * image_floats() : 0);
    batch->proprio.resize(size_t(B) * core::kProprioDim);
    batch->actions.resize(size_t(B) * H * core::kActionDim);
    batch->action_mask.resize(size_t(B) * H);
    batch->is_first.resize(B);
    batch->is_last.resize(B);
    batch->instructions.resize(B);
    batch->phases.resize(B);
    batch->episode.resize(B);
    batch->step.resize(B);
    batch->goal.resize(size_t(B) * 3);
    batch->goal_mask.resize(B);
    batch->weight.resize(B);
    batch->end_goal.resize(options_.end_goal ? size_t(B) * 3 : 0);
    batch->end_goal_mask.resize(options_.end_goal ? size_t(B) : 0);
    batch->objects.resize(size_t(B) * options_.object_slots * 3);
    batch->objects_mask.resize(size_t(B) * options_.object_slots);
    const size_t uv = options_.object_pixels ? size_t(B) * options_.object_slots * num_cameras_ : 0;
    batch->object_uv.resize(uv * 2);
    batch->object_uv_mask.resize(uv);
    batch->cue.resize(options_.cue_classes > 0 ? size_t(B) : 0);
    batch->cue_mask.resize(options_.cue_classes > 0 ? size_t(B) : 0);
  }

  // Fills slot b with step t of episode e; `rng` drives augmentation (nullptr: eval path).
  void FillStep(StepBatch* batch, int b, int64_t e, int t, core::Rng* rng) const {
    const Episode& ep = episode(e);
    const int T = ep.length();
    const int H = options_.chunk;
    const size_t frame = size_t(ep.image_height) * ep.image_width * 3;
    for (int c = 0; c < num_cameras_; ++c) {
      float* out = &batch->images[(size_t(b) * num_cameras_ + c) * image_floats()];
      CropBox box;
      TransformImage(ep.images[c].data() + size_t(t) * frame, ep.image_height, ep.image_width,
                     options_.image, rng, out, &box);
      if (options_.object_pixels) ProjectObjects(batch, b, e, c, t, box);
    }
    stats_.NormalizeProprio(ep.proprio[t].data(), &batch->proprio[size_t(b) * core::kProprioDim]);

    // chunk [a_t ... a_{t+H-1}], indices past T-1 repeat the last action with mask 0
    for (int k = 0; k < H; ++k) {
      const bool real = t + k <= T - 1;
      const int idx = real ? t + k : T - 1;
      stats_.NormalizeAction(ep.actions[idx].data(),
                             &batch->actions[(size_t(b) * H + k) * core::kActionDim]);
      batch->action_mask[size_t(b) * H + k] = real ? 1.0f : 0.0f;
    }
    batch->is_first[b] = t == 0;
    batch->is_last[b] = t == T - 1;
    batch->instructions[b] = ep.instruction;
    batch->phases[b] = ep.phases[t];
    batch->episode[b] = e;
    batch->step[b] = t;
    const EpisodeGoal& g = goals_[size_t(e)];
    const bool visible = g.has_goal && t >= g.from &&
                         (!options_.goal_until_onset || (g.onset >= 0 && t <= g.onset));
    std::copy(g.goal.begin(), g.goal.end(), batch->goal.begin() + ptrdiff_t(b) * 3);
    batch->goal_mask[b] = visible ? 1.0f : 0.0f;
    batch->weight[b] =
        g.onset >= 0 && (t == g.onset || t == g.onset - 1) ? options_.onset_weight : 1.0f;
    if (options_.end_goal) {
      const bool decided = g.onset >= 0 && t >= g.onset - 1 &&
                           (!options_.goal_until_onset || t <= g.onset);
      std::copy(g.end.begin(), g.end.end(), batch->end_goal.begin() + ptrdiff_t(b) * 3);
      batch->end_goal_mask[b] = decided ? 1.0f : 0.0f;
    }
    const int K = options_.object_slots;
    for (int k = 0; k < K; ++k) {
      const size_t i = size_t(b) * K + k;
      std::array<float, 3> o;
      batch->objects_mask[i] = ObjectAt(e, k, t, &o) ? 1.0f : 0.0f;
      std::copy(o.begin(), o.end(), batch->objects.begin() + ptrdiff_t(i) * 3);
    }
    if (options_.cue_classes > 0) {
      batch->cue[b] = std::max(g.cue, 0);
      batch->cue_mask[b] = g.cue >= 0 ? 1.0f : 0.0f;
    }
  }

  // StepBatch::object_uv and its mask of slot b for camera c at step t, through `box`.
  void ProjectObjects(StepBatch* batch, int b, int64_t e, int c, int t, const CropBox& box) const {
    const int K = options_.object_slots;
    const Episode& ep = episode(e);
    const core::CameraPose pose = ep.CameraPoseAt(c, t);
    for (int k = 0; k < K; ++k) {
      const size_t i = (size_t(b) * K + k) * num_cameras_ + c;
      double u = 0, v = 0, cu = 0, cv = 0;
      std::array<float, 3> o;
      bool in_view = ObjectAt(e, k, t, &o) && core::ProjectToImage(pose, {o[0], o[1], o[2]}, &u, &v);
      if (in_view) {
        MapToCrop(box, ep.image_height, ep.image_width, options_.image.out_size, u, v, &cu, &cv);
        in_view = std::abs(cu) < 1.0 && std::abs(cv) < 1.0;
      }
      batch->object_uv[2 * i] = in_view ? float(cu) : 0.0f;
      batch->object_uv[2 * i + 1] = in_view ? float(cv) : 0.0f;
      batch->object_uv_mask[i] = in_view ? 1.0f : 0.0f;
    }
  }

  // Base camera, frame 0 of episode e, through the same pipeline with Rng(seed) when augmenting.
  void FirstFrame(int64_t e, uint64_t seed, float* out) const {
    const Episode& ep = episode(e);
    core::Rng rng(seed);
    TransformImage(ep.images[0].data(), ep.image_height, ep.image_width, options_.image,
                   options_.augment ? &rng : nullptr, out);
  }

  // "batch B seed S rank R episodes N": what a saved state must agree with.
  std::string Fingerprint() const {
    return fmt::format("batch {} seed {} rank {} episodes {}", options_.batch, options_.seed,
                       options_.rank, num_episodes());
  }

 private:
  std::shared_ptr<const EpisodePool> pool_;
  NormStats stats_;
  LoaderOptions options_;
  int num_cameras_ = 0;
  // Object slot k of episode e at step t into *out (zeros when unknown); true when it is known
  // and visible there: from info.object<k>_*, from info.goal_from on, when the episode records
  // any of them, else from its per-step tracks (slots past its N are unknown).
  bool ObjectAt(int64_t e, int k, int t, std::array<float, 3>* out) const {
    const Episode& ep = episode(e);
    const EpisodeGoal& g = goals_[size_t(e)];
    if (g.tracks) {
      const size_t i = size_t(t) * ep.num_objects + k;
      const bool known = k < ep.num_objects && ep.object_visible[i] != 0;
      *out = known ? std::array<float, 3>{ep.object_places[3 * i], ep.object_places[3 * i + 1],
                                          ep.object_places[3 * i + 2]}
                   : std::array<float, 3>{};
      return known;
    }
    const bool known = g.object_known[size_t(k)] && t >= g.from;
    *out = known ? g.objects[size_t(k)] : std::array<float, 3>{};
    return known;
  }

  // info.<prefix>x/y/z into *out (zeros unless all three are recorded); true when they are.
  static bool InfoPoint(const std::map<std::string, double>& info, const std::string& prefix,
                        std::array<float, 3>* out) {
    const auto x = info.find(prefix + "x"), y = info.find(prefix + "y"), z = info.find(prefix + "z");
    const bool known = x != info.end() && y != info.end() && z != info.end();
    *out = known ? std::array<float, 3>{float(x->second), float(y->second), float(z->second)}
                 : std::array<float, 3>{};
    return known;
  }

  // Per episode, derived once: the onset (first step whose action translates, or -1), the
  // privileged goal of info.goal_* (zeros without one; visible from info.goal_from, else t = 0),
  // the demonstration's final tcp place,
  // the object places of info.object<k>_* (visible from the same step) and the cue class.
  struct EpisodeGoal {
    int onset = -1;
    bool has_goal = false;
    std::array<float, 3> goal{};
    std::array<float, 3> end{};  // the tcp place of the last step's proprio
    double from = 0;
    std::vector<std::array<float, 3>> objects;  // LoaderOptions::object_slots entries
    std::vector<bool> object_known;
    bool tracks = false;  // the object places come from the episode's per-step tracks
    int cue = -1;  // info.target with LoaderOptions::cue_classes > 0, else -1
  };
  std::vector<EpisodeGoal> goals_;
};

// Reads the "<magic> <version>" and fingerprint lines of a saved state.
void CheckStateHeader(std::istringstream& in, const char* magic, const std::string& fingerprint) {
  std::string line;
  std::getline(in, line);
  const std::string expect = fmt::format("{} {}", magic, kStateVersion);
  MUVLA_CHECK(line == expect,
              "loader state: header is '{}', expected '{}' (state from another "
              "loader kind or version)",
              line.substr(0, 80), expect);
  std::getline(in, line);
  MUVLA_CHECK(line == fingerprint, "loader state was saved with '{}', this loader has '{}'",
              line.substr(0, 120), fingerprint);
}

// ---------------------------------------------------------------------------------------------

// Both loaders fill batches in place (NextInto); Next() is that into a fresh batch.
class FillingLoader : public Loader {
 public:
  StepBatch Next() override {
    StepBatch batch;
    NextInto(&batch);
    return batch;
  }
};

class EpisodicStreams : public FillingLoader {
 public:
  EpisodicStreams(std::shared_ptr<const EpisodePool> pool, const NormStats& stats,
                  const LoaderOptions& options)
      : filler_(std::move(pool), stats, options) {
    const uint64_t rank_seed = core::DeriveSeed(options.seed, uint64_t(options.rank));
    slots_.resize(options.batch);
    for (int b = 0; b < options.batch; ++b) {
      slots_[b].rng = core::Rng(core::DeriveSeed(rank_seed, uint64_t(b)));
      if (options.first_frame) slots_[b].first_frame.resize(filler_.image_floats());
    }
  }

  void NextInto(StepBatch* out) override {
    StepBatch& batch = *out;
    filler_.Prepare(&batch);
    const LoaderOptions& opt = filler_.options();
    for (int b = 0; b < opt.batch; ++b) {
      Slot& s = slots_[b];

      // a stream that finished its episode (or never had one) draws the next one
      if (s.episode < 0 || s.t >= filler_.episode(s.episode).length()) {
        s.episode = s.rng.UniformInt(0, filler_.num_episodes() - 1);
        s.t = 0;
        s.first_seed = s.rng.NextU64();
        if (opt.first_frame) filler_.FirstFrame(s.episode, s.first_seed, s.first_frame.data());
      }
      filler_.FillStep(&batch, b, s.episode, s.t, opt.augment ? &s.rng : nullptr);
      if (opt.first_frame) {
        std::copy(s.first_frame.begin(), s.first_frame.end(),
                  batch.first_frame.begin() + size_t(b) * filler_.image_floats());
      }
      ++s.t;
    }
  }

  std::string SaveState() const override {
    std::string out =
        fmt::format("{} {}\n{}\n", kStreamsStateMagic, kStateVersion, filler_.Fingerprint());
    for (const Slot& s : slots_) {
      out += fmt::format("{} {} {}\n{}\n", s.episode, s.t, s.first_seed, s.rng.SaveState());
    }
    return out;
  }

  void LoadState(const std::string& state) override {
    std::istringstream in(state);
    CheckStateHeader(in, kStreamsStateMagic, filler_.Fingerprint());
    std::vector<Slot> slots(slots_.size());
    for (size_t b = 0; b < slots.size(); ++b) {
      std::string pos, rng;
      std::getline(in, pos);
      std::getline(in, rng);
      Slot& s = slots[b];
      std::istringstream ps(pos);
      ps >> s.episode >> s.t >> s.first_seed;
      MUVLA_CHECK(!ps.fail() && s.episode >= -1 && s.episode < filler_.num_episodes() && s.t >= 0 &&
                      (s.episode < 0 || s.t <= filler_.episode(s.episode).length()),
                  "loader state: slot {}: bad position line '{}'", b, pos.substr(0, 80));
      MUVLA_CHECK(s.rng.LoadState(rng), "loader state: slot {}: bad RNG state", b);
      s.first_frame = std::move(slots_[b].first_frame);
      if (!s.first_frame.empty() && s.episode >= 0) {
        filler_.FirstFrame(s.episode, s.first_seed, s.first_frame.data());
      }
    }
    slots_ = std::move(slots);
  }

 private:
  struct Slot {
    int64_t episode = -1;            // index into the pool; -1 before the first draw
    int32_t t = 0;                   // next step to yield
    uint64_t first_seed = 0;         // augmentation seed of this episode's first frame
    core::Rng rng;                   // the stream's own random numbers
    std::vector<float> first_frame;  // 3×S×S cache of the transformed first frame
  };
  SlotFiller filler_;
  std::vector<Slot> slots_;
};

// ---------------------------------------------------------------------------------------------

class ShuffledSteps : public FillingLoader {
 public:
  ShuffledSteps(std::shared_ptr<const EpisodePool> pool, const NormStats& stats,
                const LoaderOptions& options)
      : filler_(std::move(pool), stats, options),
        rng_(core::DeriveSeed(options.seed, uint64_t(options.rank))) {
    int64_t total = 0;
    for (int64_t e = 0; e < filler_.num_episodes(); ++e) {
      int64_t T = filler_.episode(e).length();
      total += options.drop_tail ? std::max<int64_t>(0, T - (options.chunk - 1)) : T;
      cumulative_.push_back(total);
    }
    MUVLA_CHECK(total > 0,
                "ShuffledSteps: no eligible step: with drop_tail every episode must "
                "be longer than chunk - 1 = {} steps",
                options.chunk - 1);
  }

  void NextInto(StepBatch* out) override {
    StepBatch& batch = *out;
    filler_.Prepare(&batch);
    const LoaderOptions& opt = filler_.options();
    for (int b = 0; b < opt.batch; ++b) {
      int64_t u = rng_.UniformInt(0, cumulative_.back() - 1);
      int64_t e = std::upper_bound(cumulative_.begin(), cumulative_.end(), u) - cumulative_.begin();
      int t = int(u - (e > 0 ? cumulative_[e - 1] : 0));
      uint64_t first_seed = rng_.NextU64();
      filler_.FillStep(&batch, b, e, t, opt.augment ? &rng_ : nullptr);
      if (opt.first_frame) {
        filler_.FirstFrame(e, first_seed, &batch.first_frame[size_t(b) * filler_.image_floats()]);
      }
    }
  }

  std::string SaveState() const override {
    return fmt::format("{} {}\n{}\n{}\n", kShuffledStateMagic, kStateVersion, filler_.Fingerprint(),
                       rng_.SaveState());
  }

  void LoadState(const std::string& state) override {
    std::istringstream in(state);
    CheckStateHeader(in, kShuffledStateMagic, filler_.Fingerprint());
    std::string rng;
    std::getline(in, rng);
    MUVLA_CHECK(rng_.LoadState(rng), "loader state: bad RNG state");
  }

 private:
  SlotFiller filler_;
  core::Rng rng_;
  std::vector<int64_t> cumulative_;  // eligible steps in episodes [0, e]
};

}  // namespace

// ---------------------------------------------------------------------------------------------

std::shared_ptr<EpisodePool> EpisodePool::Load(const std::vector<std::string>& dirs,
                                               ImageStorage images) {
  MUVLA_CHECK(!dirs.empty(), "EpisodePool::Load: no dataset directory given");
  auto pool = std::make_shared<EpisodePool>();
  for (const std::string& dir : dirs) {
    MUVLA_CHECK(std::filesystem::is_directory(dir),
                "dataset directory '{}' does not exist or is "
                "not a directory",
                dir);
    std::vector<std::string> files = core::ListFilesRecursive(dir, ".safetensors");
    MUVLA_CHECK(!files.empty(), "dataset directory '{}' holds no *.safetensors episode", dir);
    for (const std::string& f : files) {
      pool->episodes_.push_back(ReadEpisode(f, images));
      pool->paths_.push_back(f);
    }
  }
  CheckPoolConsistent(pool->episodes_, pool->paths_);
  return pool;
}

std::shared_ptr<EpisodePool> EpisodePool::FromEpisodes(std::vector<Episode> episodes) {
  MUVLA_CHECK(!episodes.empty(), "EpisodePool::FromEpisodes: no episodes");
  auto pool = std::make_shared<EpisodePool>();
  pool->episodes_ = std::move(episodes);
  for (size_t i = 0; i < pool->episodes_.size(); ++i) {
    pool->paths_.push_back(fmt::format("<episode {}>", i));
  }
  CheckPoolConsistent(pool->episodes_, pool->paths_);
  return pool;
}

int64_t EpisodePool::num_steps() const {
  int64_t n = 0;
  for (const Episode& ep : episodes_) n += ep.length();
  return n;
}

NormStats EpisodePool::ComputeStats(bool gripper_normalized, const std::string& key) const {
  std::vector<std::vector<float>> actions, proprio;
  actions.reserve(num_steps());
  proprio.reserve(num_steps());
  for (const Episode& ep : episodes_) {
    for (int t = 0; t < ep.length(); ++t) {
      actions.emplace_back(ep.actions[t].begin(), ep.actions[t].end());
      proprio.emplace_back(ep.proprio[t].begin(), ep.proprio[t].end());
    }
  }
  std::vector<bool> action_mask(core::kActionDim, true);
  action_mask[core::kActionDim - 1] = gripper_normalized;
  NormStats stats;
  stats.key = key;
  stats.action = ComputeDimStats(actions, action_mask);
  stats.proprio = ComputeDimStats(proprio, std::vector<bool>(core::kProprioDim, true));
  stats.num_transitions = num_steps();
  stats.num_trajectories = int64_t(episodes_.size());
  return stats;
}

std::unique_ptr<Loader> MakeEpisodicStreams(std::shared_ptr<const EpisodePool> pool,
                                            const NormStats& stats, const LoaderOptions& options) {
  return std::make_unique<EpisodicStreams>(std::move(pool), stats, options);
}

std::unique_ptr<Loader> MakeShuffledSteps(std::shared_ptr<const EpisodePool> pool,
                                          const NormStats& stats, const LoaderOptions& options) {
  return std::make_unique<ShuffledSteps>(std::move(pool), stats, options);
}

}  // namespace muvla::data
