#include "train/train_batch.h"

#include <algorithm>

#include "core/error.h"
#include "model/inputs.h"

namespace muvla::train {

torch::Tensor LossActionDims(const data::NormStats& stats, torch::Device device) {
  const std::vector<bool> varying = stats.VaryingActionDims();
  torch::Tensor dims = torch::zeros({int64_t(varying.size())});
  for (size_t d = 0; d < varying.size(); ++d) dims[int64_t(d)] = varying[d] ? 1.0f : 0.0f;
  return dims.to(device);
}

model::VlaInput ToVlaInput(const data::StepBatch& b, const model::Tokenizer& tokenizer,
                           const model::ModelConfig& c, torch::Device device) {
  MUVLA_CHECK(b.num_cameras == c.num_cameras && b.image_size == c.image_size && b.chunk == c.chunk,
              "batch has {} cameras at {} px with chunk {}, the model expects {} at {} px, chunk {}",
              b.num_cameras, b.image_size, b.chunk, c.num_cameras, c.image_size, c.chunk);
  const int64_t B = b.batch, S = b.image_size;
  model::VlaInput in;
  torch::Tensor images = model::TensorFromBuffer(b.images, {B, b.num_cameras, 3, S, S});
  if (c.first_frame) {
    MUVLA_CHECK(!b.first_frame.empty(), "the model needs the first frame; enable it in the loader");
    images = torch::cat({images, model::TensorFromBuffer(b.first_frame, {B, 1, 3, S, S})}, 1);
  }
  in.images = images.to(device);
  in.proprio = model::TensorFromBuffer(b.proprio, {B, c.proprio_dim}).to(device);
  model::TextTensors text = model::EncodeTexts(tokenizer, b.instructions, c.max_text_tokens);
  in.text = text.ids.to(device);
  in.text_len = text.len.to(device);
  return in;
}

TrainBatch MakeTrainBatch(const data::StepBatch& b, const model::Tokenizer& tokenizer,
                          const model::ModelConfig& c, torch::Device device) {
  TrainBatch t;
  t.input = ToVlaInput(b, tokenizer, c, device);
  const int64_t B = b.batch, H = b.chunk;
  t.is_first = torch::from_blob(const_cast<uint8_t*>(b.is_first.data()), {B}, torch::kUInt8).clone();
  t.target = model::TensorFromBuffer(b.actions, {B, H, c.action_dim}).to(device);
  t.mask = model::TensorFromBuffer(b.action_mask, {B, H}).to(device);
  t.phases = b.phases;
  if (!b.goal.empty() || !b.goal_mask.empty() || !b.weight.empty()) {  // loaders fill all three
    MUVLA_CHECK(b.goal.size() == size_t(B) * 3 && b.goal_mask.size() == size_t(B) &&
                    b.weight.size() == size_t(B),
                "batch of {}: goal has {} values (want {}), goal_mask {} and weight {} (want {})", B,
                b.goal.size(), B * 3, b.goal_mask.size(), b.weight.size(), B);
    t.goal = model::TensorFromBuffer(b.goal, {B, 3}).to(device);
    t.goal_mask = model::TensorFromBuffer(b.goal_mask, {B}).to(device);
    t.weight = model::TensorFromBuffer(b.weight, {B}).to(device);
  }
  if (!b.end_goal.empty() || !b.end_goal_mask.empty()) {
    MUVLA_CHECK(b.end_goal.size() == size_t(B) * 3 && b.end_goal_mask.size() == size_t(B),
                "batch of {}: end_goal has {} values (want {}) and end_goal_mask {} (want {})", B,
                b.end_goal.size(), B * 3, b.end_goal_mask.size(), B);
    t.end_goal = model::TensorFromBuffer(b.end_goal, {B, 3}).to(device);
    t.end_goal_mask = model::TensorFromBuffer(b.end_goal_mask, {B}).to(device);
  }
  if (!b.objects.empty() || !b.objects_mask.empty()) {
    const int64_t K = int64_t(b.objects_mask.size()) / std::max<int64_t>(B, 1);
    MUVLA_CHECK(K > 0 && b.objects_mask.size() == size_t(B * K) &&
                    b.objects.size() == size_t(B * K * 3),
                "batch of {}: objects has {} values and objects_mask {} (want B × K × 3 and B × K)",
                B, b.objects.size(), b.objects_mask.size());
    t.objects = model::TensorFromBuffer(b.objects, {B, K, 3}).to(device);
    t.objects_mask = model::TensorFromBuffer(b.objects_mask, {B, K}).to(device);
    if (!b.object_uv.empty() || !b.object_uv_mask.empty()) {
      const int64_t N = b.num_cameras;
      MUVLA_CHECK(b.object_uv_mask.size() == size_t(B * K * N) &&
                      b.object_uv.size() == size_t(B * K * N * 2),
                  "batch of {}: object_uv has {} values and object_uv_mask {} (want B × K × N × 2 "
                  "and B × K × N, K = {}, N = {})", B, b.object_uv.size(), b.object_uv_mask.size(),
                  K, N);
      t.object_uv = model::TensorFromBuffer(b.object_uv, {B, K, N, 2}).to(device);
      t.object_uv_mask = model::TensorFromBuffer(b.object_uv_mask, {B, K, N}).to(device);
    }
  }
  if (!b.cue.empty() || !b.cue_mask.empty()) {
    MUVLA_CHECK(b.cue.size() == size_t(B) && b.cue_mask.size() == size_t(B),
                "batch of {}: cue has {} values and cue_mask {} (want {} each)", B, b.cue.size(),
                b.cue_mask.size(), B);
    t.cue = torch::from_blob(const_cast<int32_t*>(b.cue.data()), {B}, torch::kInt32)
                .to(torch::kLong)
                .to(device);
    t.cue_mask = model::TensorFromBuffer(b.cue_mask, {B}).to(device);
  }
  return t;
}

}  // namespace muvla::train
