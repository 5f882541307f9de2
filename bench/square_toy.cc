// square_toy LR [ITERS=300] [KEY=VALUE ...]: can the vision encoder locate a small object at
// all? The smallest localisation problem through the real Vla at the MIKASA preset's size
// (configs/mikasa-base.toml's [model], overridden by KEY=VALUE, e.g. model.image_size=128
// model.patch_size=16 model.vision_norm=true). Each iteration is a fresh batch of 16: both
// cameras show OBJECTS (objects=K, default 1, at most 5) SQUARE-px squares (square=N, default
// image_size/16) in RememberColor5's colours on a tan table, each at a uniformly random place;
// the object head (model.object_slots = K) must predict every square's place
// (±1 dm across the image, z fixed), trained on the object loss alone with AdamW. Prints every 50
// iterations the object L1 against predicting the mean place (0.33 dm), and the spread of the
// vision tokens across the batch (near 0: the features collapsed to a constant). Because the
// batches are fresh, a falling loss is localisation, not memorisation. Deterministic (seed 0).
//
// cue=1 (objects >= 2) is RememberColor5's decisive step without the memory: camera 0 shows the
// squares, camera 1 a large square of one of their colours (the cue), and the goal head
// (model.goal_head) must predict the cued square's place (goal loss, weight 1, beside the object
// loss, weight objw=W, default 1). Printed against predicting the mean place and against the
// mean of the squares' places, the best answer of a model that locates the squares but does not
// bind the cue to one of them. model.readout_norm=batch reads the goal through BatchNorm.
// cue=2 moves the cue into the memory, as in RememberColor5: each sample is two steps, the
// cue step (camera 1 shows the cue, camera 0 the empty table) writes the memory, and the
// squares step (camera 0 the squares, camera 1 the empty table) reads it; the goal and object
// losses are taken at the squares step, and the gradient flows back through the memory write
// (TBPTT with K = 2).
// goal_after=N (with cue) trains the object loss alone for the first N iterations and adds the
// goal loss from iteration N on: a perception stage, then the binding, in one run.
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <string>
#include <vector>

#include "cli/run_config.h"
#include "core/error.h"
#include "core/process.h"
#include "diag/linear_probe.h"
#include "model/vla.h"
#include "train/trainer.h"

namespace {

using namespace muvla;

// How much of `v` (samples first) varies across samples: the std over samples (mean over the
// rest) against the RMS. Near 0: a constant that a read-out must amplify to see the samples.
void PrintSpread(const char* name, const torch::Tensor& v) {
  const double spread = v.std(0).mean().item<double>(), rms = v.pow(2).mean().sqrt().item<double>();
  std::printf("  %-14s spread %.4f  rms %.4f  ratio %.4f\n", name, spread, rms, spread / rms);
}

// The pooled action-placeholder states (B, D), the goal head's input (VlaImpl::forward).
torch::Tensor PooledPlaceholders(const model::VlaOutput& out, const model::ModelConfig& c,
                                 int64_t text_tokens) {
  const int64_t start = c.prefix_tokens() + c.memory_tokens + text_tokens;
  return out.hidden.slice(1, start, start + c.action_tokens()).mean(1);
}

// The vision encoder's stages, replayed from the model's own modules (the order of
// VlaImpl::EncodeImages for the patch stem): for each, the spread of the tokens across the batch
// (std over samples, mean over tokens and channels) against their RMS. A ratio that falls from
// stage to stage is the square's signal drowning in token-independent components.
void PrintStages(model::Vla& model, const model::ModelConfig& c, const torch::Tensor& images) {
  if (c.vit_stem != "patch") return;
  torch::NoGradGuard g;
  auto mods = model->named_modules();
  auto lin = [&](const std::string& n, const torch::Tensor& x) {
    return mods[n]->as<model::LoraLinearImpl>()->forward(x);
  };
  const int64_t B = images.size(0), N = images.size(1), S = c.image_size, p = c.patch_size, gr = S / p;
  torch::Tensor x = (images.reshape({B * N, 3, S, S}) - 0.5) / 0.5;
  x = x.reshape({B * N, 3, gr, p, gr, p}).permute({0, 2, 4, 1, 3, 5}).reshape({B * N, gr * gr, 3 * p * p});
  auto show = [&](const char* name, const torch::Tensor& t) {
    PrintSpread(name, t.reshape({B, N * gr * gr, t.size(-1)}));
  };
  show("pixels", x);
  x = lin("vit_patch_embed", x);
  show("patch embed", x);
  x = x + model->named_parameters()["vit_pos"];
  for (int i = 0; i < c.vit_layers; ++i) {
    x = mods["vit_blocks." + std::to_string(i)]->as<model::BlockImpl>()->forward(x, torch::Tensor());
    show(("vit block " + std::to_string(i)).c_str(), x);
  }
  x = mods["vit_norm"]->as<torch::nn::LayerNormImpl>()->forward(x);
  show("vit norm", x);
  x = lin("proj3", torch::gelu(lin("proj2", torch::gelu(lin("proj1", x)))));
  show("projector", x);
  std::fflush(stdout);
}

// Where does the place information get lost? Held-out R² (ridge, fit on 3/4 of `batches`
// fresh batches) of camera 0's keypoints (x, y) from their tokens at the backbone's input and
// from their final states, and of the goal and of the squares' mean place from the pooled
// action-placeholder states the goal head reads.
template <typename MakeBatch, typename Run>
void ProbeReadOut(model::Vla& model, const model::ModelConfig& c, int batches, MakeBatch make_batch,
                  Run run) {
  if (c.keypoints == 0) return;
  torch::NoGradGuard g;
  const int64_t C = c.keypoints, first = 1 + c.num_images() * c.patches_per_image();
  std::vector<torch::Tensor> kp_in, kp_out, kp_xy, pooled, goal, mean;
  for (int i = 0; i < batches; ++i) {
    auto bt = make_batch();
    model::VlaOutput out = run(bt);
    const int64_t B = out.hidden.size(0), D = out.hidden.size(2);
    kp_in.push_back(out.inputs.slice(1, first, first + C).reshape({B * C, D}));
    kp_out.push_back(out.hidden.slice(1, first, first + C).reshape({B * C, D}));
    kp_xy.push_back(out.keypoints.select(1, 0).reshape({B * C, 2}));
    pooled.push_back(PooledPlaceholders(out, c, bt.in.text.size(1)));
    goal.push_back(bt.goal.slice(1, 0, 2));
    mean.push_back(bt.objects.mean(1).slice(1, 0, 2));
  }
  auto r2 = [](const std::vector<torch::Tensor>& x, const std::vector<torch::Tensor>& y) {
    torch::Tensor xs = torch::cat(x), ys = torch::cat(y);
    return diag::ProbeR2(xs, ys, xs.size(0) * 3 / 4, 1.0);
  };
  std::printf("probe (held-out R^2): keypoint (x, y) from its input token %.3f, from its final "
              "state %.3f; from the pooled placeholders: goal %.3f, squares' mean %.3f\n",
              r2(kp_in, kp_xy), r2(kp_out, kp_xy), r2(pooled, goal), r2(pooled, mean));
  PrintSpread("pooled placeholders", torch::cat(pooled));  // what the goal head must amplify
}

int Run(double lr, int iters, std::vector<std::string> overrides) {
  int square = 0, K = 1, cue = 0, goal_after = 0;
  double object_weight = 1;
  for (auto it = overrides.begin(); it != overrides.end();) {
    auto take = [&](const char* key) {
      const size_t n = std::strlen(key);
      if (it->compare(0, n, key) != 0) return (const char*)nullptr;
      return it->c_str() + n;
    };
    const char* v = nullptr;
    if ((v = take("square="))) square = std::atoi(v);
    else if ((v = take("objects="))) K = std::atoi(v);
    else if ((v = take("cue="))) cue = std::atoi(v);
    else if ((v = take("objw="))) object_weight = std::atof(v);
    else if ((v = take("goal_after="))) goal_after = std::atoi(v);
    if (v) it = overrides.erase(it);
    else ++it;
  }
  MUVLA_CHECK(K >= 1 && K <= 5, "objects={} must be in [1, 5]", K);
  MUVLA_CHECK(cue >= 0 && cue <= 2, "cue={} must be 0, 1 or 2", cue);
  MUVLA_CHECK(cue == 0 || K >= 2, "cue={} needs objects >= 2 (got {})", cue, K);
  MUVLA_CHECK(goal_after >= 0 && (goal_after == 0 || cue), "goal_after={} needs cue and >= 0",
              goal_after);
  overrides.push_back("model.object_slots=" + std::to_string(K));
  if (cue) overrides.push_back("model.goal_head=true");
  const model::ModelConfig c =
      cli::LoadRunConfig(std::string(MUVLA_SOURCE_DIR) + "/configs/mikasa-base.toml", overrides).model;
  const int64_t S = c.image_size, B = 16, N = c.num_images();
  MUVLA_CHECK(cue == 0 || N >= 2, "cue={} needs two images (model.num_cameras = {})", cue,
              c.num_cameras);
  MUVLA_CHECK(cue != 2 || c.memory_tokens > 0, "cue=2 needs model.memory_tokens > 0");
  if (square <= 0) square = int(S / 16);
  MUVLA_CHECK(square < S, "square={} must be smaller than the image ({} px)", square, S);
  std::printf("image %lld px, patches %d px, square %d px, D %d, layers %d, vit %d x %d, lr %g\n",
              (long long)S, c.patch_size, square, c.width, c.layers, c.vit_width, c.vit_layers, lr);
  torch::manual_seed(0);
  model::Vla model(c);
  torch::optim::AdamW opt(model->parameters(), torch::optim::AdamWOptions(lr).weight_decay(0.01));
  const torch::Tensor mask = torch::ones({B, K});
  const torch::Tensor tan = torch::tensor({200.f, 150.f, 100.f}).div(255).view({3, 1, 1});
  // object k's colour: RememberColor5's palette order (red, lime, blue, yellow, magenta)
  const torch::Tensor palette = torch::tensor({1.f, 0.f, 0.f, 0.f, 1.f, 0.f, 0.f, 0.f, 1.f,
                                               1.f, 1.f, 0.f, 1.f, 0.f, 1.f}).view({5, 3, 1, 1});
  const int vision = int(N * c.patches_per_image());
  struct Batch {
    model::VlaInput in;
    model::VlaInput cue_in;  // cue=2: the cue step, whose memory write `in` reads
    torch::Tensor objects, goal;  // (B, K, 3), (B, 3) in m
  };
  auto make_batch = [&] {
    Batch bt;
    model::VlaInput& in = bt.in;
    torch::Tensor& objects = bt.objects;
    const torch::Tensor cued = cue ? torch::randint(0, K, {B}, torch::kLong) : torch::Tensor();
    const torch::Tensor rows = torch::randint(0, S - square + 1, {B, K}, torch::kLong);
    const torch::Tensor cols = torch::randint(0, S - square + 1, {B, K}, torch::kLong);
    in.images = tan.view({1, 1, 3, 1, 1}).expand({B, N, 3, S, S}).clone();
    objects = torch::zeros({B, K, 3});
    for (int64_t b = 0; b < B; ++b)
      for (int64_t k = 0; k < K; ++k) {  // later squares may cover earlier ones
        const int64_t r = rows[b][k].item<int64_t>(), q = cols[b][k].item<int64_t>();
        for (int64_t n = 0; n < (cue ? 1 : N); ++n)
          in.images[b][n].slice(1, r, r + square).slice(2, q, q + square).copy_(
              palette[k].expand({3, square, square}));
        const double half = (S - square) / 2.0;  // centre row/col -> [-0.1, 0.1] m = ±1 dm
        objects[b][k][0] = float(0.1 * (double(r) - half) / half);
        objects[b][k][1] = float(0.1 * (double(q) - half) / half);
        objects[b][k][2] = 0.02f;
      }
    torch::Tensor& goal = bt.goal;
    in.proprio = torch::zeros({B, c.proprio_dim});
    in.text = torch::full({B, 5}, 7, torch::kLong);
    in.text_len = torch::full({B}, 5, torch::kLong);
    in.memory = model->InitialMemory(B);
    if (cue) {  // camera 1: the cued colour as a square of half the image side, centred
      model::VlaInput& at = cue == 2 ? bt.cue_in : in;
      if (cue == 2) {
        at = in;
        at.images = tan.view({1, 1, 3, 1, 1}).expand({B, N, 3, S, S}).clone();
      }
      for (int64_t b = 0; b < B; ++b)
        at.images[b][1].slice(1, S / 4, S / 4 + S / 2).slice(2, S / 4, S / 4 + S / 2).copy_(
            palette[cued[b].item<int64_t>()].expand({3, S / 2, S / 2}));
      goal = objects.gather(1, cued.view({B, 1, 1}).expand({B, 1, 3})).squeeze(1);
    }
    return bt;
  };
  // the squares step's output; with cue=2 after the cue step, whose memory it reads
  auto run = [&](Batch& bt) {
    if (cue == 2) bt.in.memory = model->forward(bt.cue_in).memory;
    return model->forward(bt.in);
  };
  double window = 0, window_goal = 0, window_unbound = 0;
  for (int it = 0; it < iters; ++it) {
    Batch bt = make_batch();
    const torch::Tensor &objects = bt.objects, &goal = bt.goal;
    if (it == 0 || it == iters - 1) PrintStages(model, c, bt.in.images);
    model::VlaOutput out = run(bt);
    torch::Tensor object_loss = train::ObjectLoss(out.objects, objects, mask);
    torch::Tensor loss = object_loss;
    if (cue) {
      const torch::Tensor all = torch::ones({B});
      torch::Tensor goal_loss = train::GoalLoss(out.goal, goal, all);
      loss = it < goal_after ? object_loss : object_weight * object_loss + goal_loss;
      window_goal += goal_loss.item<double>();
      window_unbound += train::GoalLoss(10.0 * objects.mean(1), goal, all).item<double>();
    }
    opt.zero_grad();
    loss.backward();
    opt.step();
    window += object_loss.item<double>();
    if ((it + 1) % 50 == 0 || it == iters - 1) {
      const int n = (it + 1) % 50 == 0 ? 50 : (it + 1) % 50;
      const double spread = out.inputs.slice(1, 1, 1 + vision).std(0).mean().item<double>();
      std::printf("it %4d  object L1 (mean of the last %d) %.3f dm, predicting the mean 0.333, "
                  "vision-token spread %.4f\n", it + 1, n, window / n, spread);
      if (cue)
        std::printf("         goal L1 %.3f dm, the mean of the squares' places (no binding) %.3f\n",
                    window_goal / n, window_unbound / n);
      std::fflush(stdout);
      window = window_goal = window_unbound = 0;
    }
  }
  if (cue) ProbeReadOut(model, c, 24, make_batch, run);
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  muvla::core::ConfigureProcess();
  if (argc < 2) {
    std::fprintf(stderr, "usage: square_toy LR [ITERS=300] [KEY=VALUE ...]\n");
    return 2;
  }
  try {
    const double lr = std::atof(argv[1]);
    const int iters = argc > 2 ? std::atoi(argv[2]) : 300;
    MUVLA_CHECK(lr > 0 && iters > 0, "LR and ITERS must be positive (got '{}', {})", argv[1], iters);
    return Run(lr, iters, std::vector<std::string>(argv + 3, argv + argc));
  } catch (const std::exception& e) {
    std::fprintf(stderr, "square_toy: %s\n", e.what());
    return 1;
  }
}
