// StepBatch: what a loader hands the trainer for one step of B slots. Plain buffers, no torch.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

namespace muvla::data {

struct StepBatch {
  int batch = 0;        // B
  int num_cameras = 0;  // N_img (without the optional first frame)
  int image_size = 0;   // S
  int chunk = 0;        // H
  std::vector<float> images;        // B × N_img × 3 × S × S, [0, 1]
  std::vector<float> first_frame;   // B × 3 × S × S (base camera, frame 0) or empty
  std::vector<float> proprio;       // B × 7, normalised
  std::vector<float> actions;       // B × H × 7, normalised; past the end = last action repeated
  std::vector<float> action_mask;   // B × H, 1 = real step, 0 = past the episode end
  std::vector<uint8_t> is_first;    // B, 1 exactly when the slot starts a new episode
  std::vector<uint8_t> is_last;     // B
  std::vector<std::string> instructions;  // B
  std::vector<std::string> phases;        // B phase names (for per-phase loss logging)
  std::vector<int64_t> episode;     // B, index into the pool
  std::vector<int32_t> step;        // B, t within the episode
  // The episode's privileged goal (info.goal_x/y/z, m) and 1 where it is known and visible at
  // this step (t >= info.goal_from; with LoaderOptions::goal_until_onset also t <= the first
  // move); 0 and mask 0 for episodes without one.
  std::vector<float> goal;          // B × 3
  std::vector<float> goal_mask;     // B
  // With LoaderOptions::end_goal: the episode's last tcp place (proprio x, y, z of its final
  // step, m) and 1 at the decision steps and after (t >= onset - 1; with goal_until_onset also
  // t <= onset), 0 elsewhere and in episodes whose expert never moves. Empty otherwise.
  std::vector<float> end_goal;      // B × 3
  std::vector<float> end_goal_mask; // B
  // Per-sample loss weight: LoaderOptions::onset_weight on the decision steps (the step of the
  // expert's first move and the one before it), 1 elsewhere.
  std::vector<float> weight;        // B
  // Every object's place by identity (info.object<k>_x/y/z, m) for k < LoaderOptions::
  // object_slots = K, with mask 1 where object k exists and is visible (t >= info.goal_from).
  std::vector<float> objects;       // B × K × 3 (empty when K = 0)
  std::vector<float> objects_mask;  // B × K
  // With LoaderOptions::object_pixels: object k's place projected into camera n's model image,
  // (u, v) in [-1, 1]² (u right, v down, as the keypoint encoder's soft-argmax), and mask 1
  // where objects_mask is 1 and the point lies in front of the camera and inside the image.
  std::vector<float> object_uv;       // B × K × N_img × 2 (empty without object_pixels)
  std::vector<float> object_uv_mask;  // B × K × N_img
  // With LoaderOptions::cue_classes = C > 0: the episode's cue class (info.target) at every
  // step, and mask 1 where it is recorded (0 and mask 0 for episodes without one).
  std::vector<int32_t> cue;         // B (empty when C = 0)
  std::vector<float> cue_mask;      // B
};

}  // namespace muvla::data
