// probe_memory CHECKPOINT EPISODE_DIR: does the memory carry the cue, and does the backbone
// carry the lateral action? Two linear probes on a trained DelayedCue or RememberColor
// checkpoint (first free step = the reveal), evaluated on
// a held-out third of the samples (docs/RESULTS.md, "Still open"):
//   1. ridge regression from the memory read at the first free step (written during the empty
//      phase, so the colour can only have been carried) to the one-hot cue colour: accuracy;
//      the same from the pooled action-placeholder state there (the goal pointer's input: has
//      the colour reached the read side?), and the pointer's top slot against the cue;
//   2. ridge regression from the final hidden states at chunk step 0's read-out positions to
//      the normalised dx target, against the model's own head (R², both on the same samples);
//   3. the head's dx error at the first free step (the decisive one) against predicting 0;
//   4. the head's dx error per step relative to the first free step (r = -4 … +5) and chunk
//      entry, against predicting 0: where the colour-dependent targets are learned at all
//      (r < 0 with the cue visible, r < 0 in the empty phase from memory, r = 0 decisive);
//   5. with a goal head (model.goal_head): its L1 error (dm) against the privileged goal per
//      step r = 0 … +5, against predicting the goals' mean: does the model know where the
//      target is when the candidates appear?
//   6. with an object head (model.object_slots): its L1 error (dm) per step r = 0 … +5 against
//      predicting each object's mean place, overall and per object: does the context say where
//      each object is?
//   7. with keypoints: for each object, the keypoint map (per image) whose (x, y) at the reveal
//      best predicts the object's place (held-out R² of a linear probe): which objects the
//      maps have found at all, whatever the object head makes of them.
//   8. with keypoints and episodes recorded with camera poses: map k's (x, y) against object
//      k's projected pixel, per object and image, over the steps r = 0 … +5 where it is in view
//      (the heatmap loss's target): mean distance in model pixels and the share within 2 px.
// The episodes stream through the recurrent loop as in training (TBPTT(1) write rule, no
// augmentation), so the memory is what the policy would carry.
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>

#include "core/error.h"
#include "core/process.h"
#include "diag/linear_probe.h"
#include "train/checkpoint.h"
#include "train/trainer.h"

namespace {

using namespace muvla;
using diag::R2;
using diag::Ridge;
using diag::Standardise;

int Run(const std::string& checkpoint, const std::string& episodes, int batches) {
  train::LoadedCheckpoint ck = train::LoadCheckpoint(checkpoint);
  auto pool = data::EpisodePool::Load({episodes});
  data::LoaderOptions lo;
  lo.batch = 16;
  lo.chunk = ck.model_config.chunk;
  lo.image.out_size = ck.model_config.image_size;
  lo.augment = false;
  lo.object_slots = ck.model_config.object_slots;
  lo.object_pixels = lo.object_slots > 0 && ck.model_config.keypoints >= lo.object_slots &&
                     std::all_of(pool->episodes().begin(), pool->episodes().end(),
                                 [](const data::Episode& e) { return e.has_camera_poses(); });
  auto loader = data::MakeEpisodicStreams(pool, ck.stats, lo);
  train::TbpttRule rule(1);
  torch::NoGradGuard no_grad;
  torch::Tensor memory = ck.model->InitialMemory(lo.batch);
  const int64_t A = ck.model_config.action_dim;
  std::vector<torch::Tensor> mem_x, read_x, dx, head_dx;
  std::vector<int64_t> colour;
  // at the reveal: the pooled action-placeholder state (the goal and cue heads' input) and its
  // episode's cue; the goal pointer's top slot against the cue (RememberColor: slot = object)
  std::vector<torch::Tensor> pooled_x;
  std::vector<int64_t> pooled_colour;
  int64_t pointer_hits = 0, pointer_n = 0;
  constexpr int kFirstRel = -4, kRels = 10;
  const int64_t H = ck.model_config.chunk;
  std::vector<double> grid_err(size_t(kRels * H)), grid_zero(size_t(kRels * H)),
      grid_n(size_t(kRels * H));
  constexpr int kGoalRels = 6;
  std::vector<std::vector<torch::Tensor>> goal_pred(kGoalRels), goal_true(kGoalRels);
  // object head: per r, the (K, 3) predictions, places (dm) and masks of each sample
  std::vector<std::vector<torch::Tensor>> obj_pred(kGoalRels), obj_true(kGoalRels),
      obj_mask(kGoalRels);
  // keypoints (N, C, 2) at the reveal, where the arm is at home; obj_true[0] holds the places
  std::vector<torch::Tensor> kp_reveal;
  // object_pixels: per (object, image), the summed distance (model px), count within 2 px, count
  const int64_t K = lo.object_slots, N_img = ck.model_config.num_cameras;
  std::vector<double> pix_dist(size_t(K * N_img)), pix_near(size_t(K * N_img)), pix_n(size_t(K * N_img));
  for (int i = 0; i < batches; ++i) {
    data::StepBatch sb = loader->Next();
    train::TrainBatch tb = train::MakeTrainBatch(sb, ck.tokenizer, ck.model_config, torch::kCPU);
    model::VlaInput in = tb.input;
    in.memory = model::ApplyReset(memory, tb.is_first, ck.model->InitialMemory(lo.batch));
    model::VlaOutput out = ck.model->forward(in);
    const auto pred = out.actions.accessor<float, 3>();
    const auto target = tb.target.accessor<float, 3>();
    const auto mask = tb.mask.accessor<float, 2>();
    for (int b = 0; b < lo.batch; ++b) {
      const int64_t start = out.context_length[b].item<int64_t>() - 1;
      read_x.push_back(out.hidden[b].slice(0, start, start + A).reshape({-1}));
      dx.push_back(tb.target[b][0][0]);
      head_dx.push_back(out.actions[b][0][0]);
      const auto& info = pool->episodes()[size_t(sb.episode[size_t(b)])].info;
      // DelayedCue: target_colour; RememberColor: target (the object index, one per colour)
      const char* cue_key = info.count("target_colour") ? "target_colour" : "target";
      MUVLA_CHECK(info.count("cue_steps") && info.count("empty_steps") && info.count(cue_key),
                  "{}: episodes lack the cue info (cue_steps, empty_steps, target_colour or "
                  "target)", episodes);
      const int rel = sb.step[size_t(b)] - int(info.at("cue_steps") + info.at("empty_steps"));
      if (out.goal.defined() && tb.goal_mask[b].item<float>() > 0 && rel >= 0 && rel < kGoalRels) {
        goal_pred[size_t(rel)].push_back(out.goal[b]);
        goal_true[size_t(rel)].push_back(tb.goal[b] * 10.0);  // decimetres, as GoalLoss
      }
      if (out.objects.defined() && tb.objects.defined() && rel >= 0 && rel < kGoalRels) {
        obj_pred[size_t(rel)].push_back(out.objects[b]);
        obj_true[size_t(rel)].push_back(tb.objects[b] * 10.0);
        obj_mask[size_t(rel)].push_back(tb.objects_mask[b]);
        if (rel == 0 && out.keypoints.defined()) kp_reveal.push_back(out.keypoints[b]);
        for (int64_t k = 0; lo.object_pixels && k < K; ++k)
          for (int64_t img = 0; img < N_img; ++img) {
            if (tb.object_uv_mask[b][k][img].item<float>() == 0) continue;
            const double px = (out.keypoints[b][img][k] - tb.object_uv[b][k][img]).norm().item<double>() *
                              ck.model_config.image_size / 2.0;
            const size_t cell = size_t(k * N_img + img);
            pix_dist[cell] += px;
            pix_near[cell] += px <= 2.0;
            pix_n[cell] += 1;
          }
      }
      if (rel == 0 && ck.model_config.memory_tokens > 0) {
        mem_x.push_back(in.memory[b].reshape({-1}));
        colour.push_back(int64_t(info.at(cue_key)));
      }
      if (rel == 0) {
        const int64_t ctx = out.context_length[b].item<int64_t>(), HA = H * A;
        pooled_x.push_back(out.hidden[b].slice(0, ctx, ctx + HA).mean(0));
        pooled_colour.push_back(int64_t(info.at(cue_key)));
        if (out.goal_weights.defined()) {
          pointer_hits += out.goal_weights[b].argmax().item<int64_t>() == int64_t(info.at(cue_key));
          pointer_n += 1;
        }
      }
      for (int64_t k = 0; k < H && rel >= kFirstRel && rel < kFirstRel + kRels; ++k) {
        if (mask[b][k] == 0.0f) continue;
        const size_t cell = size_t((rel - kFirstRel) * H + k);
        grid_err[cell] += std::fabs(double(pred[b][k][0]) - double(target[b][k][0]));
        grid_zero[cell] += std::fabs(double(target[b][k][0]));
        grid_n[cell] += 1;
      }
    }
    memory = rule.Next(out.memory, in.memory);
  }
  // held-out accuracy of a ridge one-hot classifier from xs to labels (first 2/3 train)
  auto probe_class = [](const char* what, const std::vector<torch::Tensor>& xs,
                        const std::vector<int64_t>& labels) {
    const int64_t n = int64_t(xs.size()), train = n * 2 / 3;
    torch::Tensor x = Standardise(torch::stack(xs), train);
    const int64_t classes = *std::max_element(labels.begin(), labels.end()) + 1;
    torch::Tensor y = torch::zeros({n, classes});
    for (int64_t i = 0; i < n; ++i) y[i][labels[size_t(i)]] = 1.0f;
    torch::Tensor pred = x.slice(0, train).mm(Ridge(x, y, train, 1.0)).argmax(1);
    int64_t correct = 0;
    for (int64_t i = train; i < n; ++i) correct += pred[i - train].item<int64_t>() == labels[size_t(i)];
    std::printf("%s -> cue colour: held-out accuracy %.3f (%lld train, %lld test samples; "
                "chance %.3f)\n", what, double(correct) / double(n - train), (long long)train,
                (long long)(n - train), 1.0 / double(classes));
  };
  if (!mem_x.empty())
    probe_class("memory at the first free step", mem_x, colour);
  else
    std::printf("memory probe skipped: the model has no memory tokens\n");
  if (!pooled_x.empty())
    probe_class("pooled action-placeholder state at the first free step (the pointer's input)",
                pooled_x, pooled_colour);
  if (pointer_n > 0)
    std::printf("goal pointer's top slot at the first free step is the cue's object: %.3f "
                "(%lld samples)\n", double(pointer_hits) / double(pointer_n), (long long)pointer_n);
  const int64_t n = int64_t(read_x.size()), train = n * 2 / 3;
  torch::Tensor x = Standardise(torch::stack(read_x), train), y = torch::stack(dx).view({n, 1});
  torch::Tensor probe = x.slice(0, train).mm(Ridge(x, y, train, 1.0));
  torch::Tensor head = torch::stack(head_dx).view({n, 1}).slice(0, train);
  std::printf("chunk step 0 dx, %lld held-out samples: R2 of a linear probe on the read-out "
              "hidden states %.3f, of the model's head %.3f\n",
              (long long)(n - train), R2(probe, y.slice(0, train)), R2(head, y.slice(0, train)));
  // the decisive step is the grid's cell r = 0, chunk entry 0 (always unmasked)
  const size_t first = size_t(-kFirstRel * H);
  const double first_n = std::max(grid_n[first], 1.0);
  std::printf("first free step (the decisive one, %.0f samples): head |dx error| %.3f, predicting 0 "
              "%.3f\n", grid_n[first], grid_err[first] / first_n, grid_zero[first] / first_n);
  std::printf("head |dx error| / predicting 0, by step r relative to the first free step "
              "(rows) and chunk entry (columns):\n");
  for (int r = 0; r < kRels; ++r) {
    std::printf("r = %+d ", r + kFirstRel);
    for (int64_t k = 0; k < H; ++k) {
      const size_t cell = size_t(r * H + k);
      const double n = std::max(grid_n[cell], 1.0);
      std::printf(" %.2f/%.2f", grid_err[cell] / n, grid_zero[cell] / n);
    }
    std::printf("\n");
  }
  if (!goal_pred[0].empty()) {
    std::vector<torch::Tensor> all;
    for (const auto& g : goal_true) all.insert(all.end(), g.begin(), g.end());
    const torch::Tensor mean = torch::stack(all).mean(0);
    std::printf("goal head |error| (dm) by step r from the first free step, against predicting "
                "the goals' mean:\n");
    for (int r = 0; r < kGoalRels && !goal_pred[size_t(r)].empty(); ++r) {
      const torch::Tensor p = torch::stack(goal_pred[size_t(r)]), t = torch::stack(goal_true[size_t(r)]);
      std::printf("r = %+d  %.3f / %.3f  (%lld samples)\n", r, (p - t).abs().mean().item<double>(),
                  (t - mean).abs().mean().item<double>(), (long long)p.size(0));
    }
  }
  if (!obj_pred[0].empty()) {
    std::vector<torch::Tensor> all_t, all_m, all_p;
    for (int r = 0; r < kGoalRels; ++r) {
      all_t.insert(all_t.end(), obj_true[size_t(r)].begin(), obj_true[size_t(r)].end());
      all_m.insert(all_m.end(), obj_mask[size_t(r)].begin(), obj_mask[size_t(r)].end());
      all_p.insert(all_p.end(), obj_pred[size_t(r)].begin(), obj_pred[size_t(r)].end());
    }
    const torch::Tensor mt = torch::stack(all_m).unsqueeze(-1);  // (n, K, 1)
    const torch::Tensor t_all = torch::stack(all_t);
    const torch::Tensor mean = (t_all * mt).sum(0) / mt.sum(0).clamp_min(1);  // (K, 3)
    std::printf("object head |error| (dm) by step r from the first free step, against predicting "
                "each object's mean place:\n");
    for (int r = 0; r < kGoalRels && !obj_pred[size_t(r)].empty(); ++r) {
      const torch::Tensor p = torch::stack(obj_pred[size_t(r)]), t = torch::stack(obj_true[size_t(r)]);
      const torch::Tensor m = torch::stack(obj_mask[size_t(r)]).unsqueeze(-1);
      const double count = m.sum().item<double>() * 3;
      // spread of the predictions across samples against that of the places: a head whose
      // output ignores the image has spread 0
      std::printf("r = %+d  %.3f / %.3f  (%lld samples; across-sample std of x, y: predicted "
                  "%.3f %.3f, true %.3f %.3f dm)\n", r,
                  ((p - t).abs() * m).sum().item<double>() / std::max(count, 1.0),
                  ((t - mean).abs() * m).sum().item<double>() / std::max(count, 1.0),
                  (long long)p.size(0), p.select(2, 0).std(0).mean().item<double>(),
                  p.select(2, 1).std(0).mean().item<double>(),
                  t.select(2, 0).std(0).mean().item<double>(),
                  t.select(2, 1).std(0).mean().item<double>());
    }
    // per object (slot k is the task's object k, e.g. RememberColor's k-th palette colour),
    // pooled over r = 0 … +5: which objects the context locates
    const torch::Tensor p_all = torch::stack(all_p);
    const std::vector<int64_t> samples_xyz = {0, 2};
    const torch::Tensor count = (mt.sum(samples_xyz) * 3).clamp_min(1);
    const torch::Tensor err = ((p_all - t_all).abs() * mt).sum(samples_xyz) / count;
    const torch::Tensor base = ((t_all - mean).abs() * mt).sum(samples_xyz) / count;
    std::printf("per object, r = 0 … +%d pooled (head / mean place):", kGoalRels - 1);
    for (int64_t k = 0; k < p_all.size(1); ++k)
      std::printf("  %lld: %.3f / %.3f", (long long)k, err[k].item<double>(), base[k].item<double>());
    std::printf("\n");
  }
  if (kp_reveal.size() >= 8) {
    // which keypoint map, in which image, says where object k is: held-out R² of a linear
    // probe from one map's (x, y) to the object's (x, y) at the reveal (the arm at home, so
    // the mapping from image to table is fixed in every camera); the best map per image
    const torch::Tensor kp = torch::stack(kp_reveal), obj = torch::stack(obj_true[0]);
    const int64_t n = kp.size(0), train = n * 3 / 4;
    std::printf("object k's place from one keypoint map at the reveal (held-out R^2 of a linear "
                "probe, %lld samples; best map per image):\n", (long long)n);
    for (int64_t k = 0; k < obj.size(1); ++k) {
      std::printf("  object %lld:", (long long)k);
      for (int64_t img = 0; img < kp.size(1); ++img) {
        double best = -1e9;
        int64_t best_map = 0;
        for (int64_t c = 0; c < kp.size(2); ++c) {
          const double r2 = diag::ProbeR2(kp.select(1, img).select(1, c),
                                           obj.select(1, k).slice(1, 0, 2), train, 1e-3);
          if (r2 > best) best = r2, best_map = c;
        }
        std::printf("  image %lld map %2lld R^2 %.3f", (long long)img, (long long)best_map, best);
      }
      std::printf("\n");
    }
    // a map whose (x, y) barely moves across scenes sits on something static (the arm, an edge)
    std::printf("each map's across-sample std of (x, y) at the reveal, image by image (of [-1, 1]):\n");
    const torch::Tensor spread = kp.std(0).mean(-1);  // (N, C)
    for (int64_t img = 0; img < kp.size(1); ++img) {
      std::printf("  image %lld:", (long long)img);
      for (int64_t c = 0; c < kp.size(2); ++c) std::printf(" %.3f", spread[img][c].item<double>());
      std::printf("\n");
    }
  }
  if (lo.object_pixels) {
    std::printf("map k against object k's projected pixel, r = 0 … +%d where in view (mean "
                "distance in %lld px images, share within 2 px, samples):\n", kGoalRels - 1,
                (long long)ck.model_config.image_size);
    for (int64_t k = 0; k < K; ++k) {
      std::printf("  object %lld:", (long long)k);
      for (int64_t img = 0; img < N_img; ++img) {
        const size_t cell = size_t(k * N_img + img);
        const double n = std::max(pix_n[cell], 1.0);
        std::printf("  image %lld %.2f px, %.2f, %.0f", (long long)img, pix_dist[cell] / n,
                    pix_near[cell] / n, pix_n[cell]);
      }
      std::printf("\n");
    }
  }
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  muvla::core::ConfigureProcess();
  if (argc < 3 || argc > 4) {
    std::fprintf(stderr, "usage: probe_memory CHECKPOINT EPISODE_DIR [BATCHES=600]\n");
    return 2;
  }
  try {
    const int batches = argc == 4 ? std::atoi(argv[3]) : 600;
    MUVLA_CHECK(batches > 0, "BATCHES must be a positive integer, got '{}'", argv[3]);
    return Run(argv[1], argv[2], batches);
  } catch (const std::exception& e) {
    std::fprintf(stderr, "probe_memory: %s\n", e.what());
    return 1;
  }
}
