#include "model/config.h"

#include <algorithm>

#include <nlohmann/json.hpp>

#include "core/config.h"
#include "core/error.h"
#include "core/json_file.h"

namespace muvla::model {

// One table of fields, used by JSON and TOML readers and the writer, so they cannot drift.
#define MUVLA_MODEL_FIELDS(X)                                                               \
  X(image_size) X(patch_size) X(num_cameras) X(first_frame) X(vit_width) X(vit_layers)       \
  X(vit_heads) X(vit_mlp) X(vit_stem) X(vision_norm) X(keypoints) X(keypoint_channels)        \
  X(keypoint_stride) X(keypoint_temperature) X(keypoint_presence) X(keypoint_features)        \
  X(width) X(layers) X(heads) X(mlp_hidden) X(rope_theta) X(norm_eps)                         \
  X(vocab_size) X(max_text_tokens) X(chunk) X(action_dim) X(proprio_dim) X(head_blocks)      \
  X(action_queries) X(goal_head) X(goal_pointer) X(goal_to_action) X(goal_reads_memory) X(cue_classes) X(readout_norm) X(object_slots) X(object_tied_keypoints)    \
  X(memory_tokens) X(memory_init_std) X(memory_write_scale) X(lora_rank) X(lora_alpha)       \
  X(dtype) X(compute) X(device)

const char* MaskModeName(MaskMode mode) { return mode == MaskMode::kCustom ? "custom" : "full"; }

MaskMode MaskModeFromName(const std::string& name) {
  if (name == "custom") return MaskMode::kCustom;
  if (name == "full") return MaskMode::kFull;
  MUVLA_FAIL("unknown mask mode '{}' (valid: custom, full)", name);
}

void ModelConfig::Validate() const {
  auto positive = [](const char* name, int v) {
    MUVLA_CHECK(v > 0, "model config: {} must be > 0, got {}", name, v);
  };
  positive("image_size", image_size);
  positive("patch_size", patch_size);
  positive("num_cameras", num_cameras);
  positive("vit_width", vit_width);
  positive("vit_heads", vit_heads);
  positive("width", width);
  positive("layers", layers);
  positive("heads", heads);
  positive("mlp_hidden", mlp_hidden);
  positive("vocab_size", vocab_size);
  positive("max_text_tokens", max_text_tokens);
  positive("chunk", chunk);
  positive("action_dim", action_dim);
  positive("proprio_dim", proprio_dim);
  MUVLA_CHECK(image_size % patch_size == 0,
              "model config: image_size {} is not a multiple of patch_size {}", image_size,
              patch_size);
  MUVLA_CHECK(width % heads == 0, "model config: width {} is not divisible by heads {}", width,
              heads);
  MUVLA_CHECK((width / heads) % 2 == 0, "model config: head dim {} must be even for RoPE",
              width / heads);
  MUVLA_CHECK(vit_width % vit_heads == 0,
              "model config: vit_width {} is not divisible by vit_heads {}", vit_width, vit_heads);
  MUVLA_CHECK(vit_layers >= 0 && head_blocks >= 0 && memory_tokens >= 0 && lora_rank >= 0 &&
                  object_slots >= 0 && keypoints >= 0,
              "model config: vit_layers, head_blocks, memory_tokens, lora_rank, object_slots and "
              "keypoints must be >= 0");
  MUVLA_CHECK(keypoint_temperature > 0, "model config: keypoint_temperature must be > 0, got {}",
              keypoint_temperature);
  MUVLA_CHECK(keypoints == 0 || (keypoint_channels > 0 && keypoint_stride >= 1 &&
                                  keypoint_stride <= 5 && image_size % keypoint_stride == 0),
              "model config: keypoints need keypoint_channels > 0 (got {}) and a keypoint_stride "
              "in 1…5 that divides image_size (got {} and {})", keypoint_channels, keypoint_stride,
              image_size);
  MUVLA_CHECK(!object_tied_keypoints || (object_slots > 0 && keypoints >= object_slots),
              "model config: object_tied_keypoints needs object_slots > 0 and keypoints >= "
              "object_slots (got object_slots {}, keypoints {})", object_slots, keypoints);
  MUVLA_CHECK(!goal_pointer || (goal_head && object_slots > 0),
              "model config: goal_pointer needs goal_head = true and object_slots > 0 (got "
              "goal_head {}, object_slots {})", goal_head, object_slots);
  MUVLA_CHECK(!goal_to_action || goal_head, "model config: goal_to_action needs goal_head = true");
  MUVLA_CHECK(!goal_reads_memory || (goal_head && memory_tokens > 0),
              "model config: goal_reads_memory needs goal_head = true and memory_tokens > 0 (got "
              "goal_head = {}, memory_tokens = {})", goal_head, memory_tokens);
  MUVLA_CHECK(cue_classes >= 0 && cue_classes != 1,
              "model config: cue_classes must be 0 (no cue head) or >= 2, got {}", cue_classes);
  MUVLA_CHECK(vit_stem == "patch" || vit_stem == "conv",
              "model config: vit_stem must be patch or conv, got '{}'", vit_stem);
  MUVLA_CHECK(vit_stem != "conv" || (patch_size >= 2 && (patch_size & (patch_size - 1)) == 0),
              "model config: vit_stem = \"conv\" needs a power-of-2 patch_size, got {}",
              patch_size);
  MUVLA_CHECK(readout_norm == "layer" || readout_norm == "batch",
              "model config: readout_norm must be layer or batch, got '{}'", readout_norm);
  MUVLA_CHECK(dtype == "float32" || dtype == "bfloat16",
              "model config: dtype must be float32 or bfloat16, got '{}'", dtype);
  MUVLA_CHECK(compute == "float32" || compute == "bfloat16",
              "model config: compute must be float32 or bfloat16, got '{}'", compute);
}

std::vector<int> ModelConfig::conv_stem_channels() const {
  int n = 0;
  while ((1 << (n + 1)) <= patch_size) ++n;  // log2(patch_size) stride-2 layers
  std::vector<int> channels(n);
  for (int i = 0; i < n; ++i) channels[i] = std::max(16, vit_width >> (n - 1 - i));
  return channels;
}

std::string ModelConfig::ToJson() const {
  nlohmann::ordered_json j;
#define X(f) j[#f] = f;
  MUVLA_MODEL_FIELDS(X)
#undef X
  j["mask_mode"] = MaskModeName(mask_mode);
  return j.dump(2);
}

ModelConfig ModelConfig::FromJson(const std::string& text, const std::string& source) {
  nlohmann::json j;
  try {
    j = nlohmann::json::parse(text);
  } catch (const std::exception& e) {
    MUVLA_FAIL("{}: model config is not valid JSON: {}", source, e.what());
  }
  MUVLA_CHECK(j.is_object(), "{}: the model config must be a JSON object, got a {}", source,
              j.type_name());
  ModelConfig c;
#define X(f) core::ReadJsonField(j, #f, c.f, source);
  MUVLA_MODEL_FIELDS(X)
#undef X
  std::string mask_mode = MaskModeName(c.mask_mode);
  core::ReadJsonField(j, "mask_mode", mask_mode, source);
  c.mask_mode = MaskModeFromName(mask_mode);
  for (auto it = j.begin(); it != j.end(); ++it) {
    bool known = it.key() == "mask_mode";
#define X(f) known = known || it.key() == #f;
    MUVLA_MODEL_FIELDS(X)
#undef X
    MUVLA_CHECK(known, "{}: unknown model config field '{}'", source, it.key());
  }
  c.Validate();
  return c;
}

namespace {
void Read(const core::Config& cfg, const std::string& key, int& v) {
  v = cfg.GetInteger<int>(key, v);
}
void Read(const core::Config& cfg, const std::string& key, float& v) {
  v = cfg.GetFloat(key, v);
}
void Read(const core::Config& cfg, const std::string& key, bool& v) { v = cfg.GetBool(key, v); }
void Read(const core::Config& cfg, const std::string& key, std::string& v) {
  v = cfg.GetString(key, v);
}
}  // namespace

ModelConfig ModelConfig::FromConfig(const core::Config& cfg, const ModelConfig& base) {
  ModelConfig c = base;
#define X(f) Read(cfg, "model." #f, c.f);
  MUVLA_MODEL_FIELDS(X)
#undef X
  c.mask_mode = MaskModeFromName(cfg.GetString("model.mask_mode", MaskModeName(c.mask_mode)));
  c.Validate();
  return c;
}

ModelConfig Llama7bConfig() {
  ModelConfig c;
  c.image_size = 224;
  c.patch_size = 14;
  c.vit_width = 1024;
  c.vit_layers = 24;
  c.vit_heads = 16;
  c.vit_mlp = 4096;
  c.width = 4096;
  c.layers = 32;
  c.heads = 32;
  c.mlp_hidden = 11008;
  c.vocab_size = 32064;
  c.max_text_tokens = 64;
  c.memory_tokens = 64;
  c.action_queries = false;  // OFT: zero placeholders on a pretrained Llama
  c.lora_rank = 32;
  c.lora_alpha = 16.0f;
  c.dtype = "bfloat16";
  c.device = "cuda";
  return c;
}

}  // namespace muvla::model

namespace muvla::model {

double ForwardFlops(const ModelConfig& c, int64_t text_tokens) {
  const double np = c.patches_per_image(), W = c.vit_width, D = c.width;
  const double p_in = 3.0 * c.patch_size * c.patch_size;
  // vision, per image: patch embedding, blocks (qkvo + GELU MLP + attention), projector
  double vit = np * p_in * W;
  if (c.vit_stem == "conv") {  // 3×3 stride-2 layers, then 1×1 to W
    vit = 0;
    double side = c.image_size, in = 3;
    for (int out : c.conv_stem_channels()) {
      side /= 2;
      vit += side * side * in * out * 9;
      in = out;
    }
    vit += np * in * W;
  }
  vit += c.vit_layers * (np * (4 * W * W + 2 * W * c.vit_mlp) + 2 * np * np * W);
  vit += np * (W * 4 * W + 4 * W * D + D * D);
  if (c.keypoints > 0) {  // conv net at 1/stride resolution, then the token MLP per keypoint
    const double side = double(c.image_size) / c.keypoint_stride, ch = c.keypoint_channels;
    vit += side * side * (3 * ch * 25 + ch * ch * 9 + ch * c.keypoints * 9);
    if (c.keypoint_features) vit += side * side * c.keypoints * ch;  // the pooled features
    vit += c.keypoints * (c.keypoint_inputs() * D + D * D);
  }
  double flops = c.num_images() * vit;
  flops += c.proprio_dim * D + D * D;  // proprio projector
  const double L = c.prefix_tokens() + c.memory_tokens + text_tokens +
                   c.action_tokens() + 1;
  flops += c.layers * (L * (4 * D * D + 3 * D * c.mlp_hidden) + 2 * L * L * D);
  // head: per chunk step A·D -> D, blocks D -> D, D -> A
  flops += c.chunk * (c.action_dim * D * D + c.head_blocks * D * D + D * c.action_dim);
  if (c.goal_head) flops += D * D + (c.goal_pointer ? c.object_slots : 3) * D;
  if (c.goal_to_action) flops += (3 + c.proprio_dim) * c.action_dim * D;
  if (c.goal_reads_memory) flops += c.memory_tokens * D * D;
  if (c.cue_classes > 0) flops += D * D + c.cue_classes * D;
  if (c.object_slots > 0 && c.keypoints > 0 && !c.object_tied_keypoints) {  // one MLP, all maps
    flops += (2.0 * c.keypoint_tokens() + D) * D + D * 3 * c.object_slots;
  } else if (c.object_slots > 0) {  // [token scores, expected coordinates,] the MLP per object
    const double nv = c.num_images() * np, K = c.object_slots, N = c.num_images();
    if (!c.object_tied_keypoints) flops += nv * D * K + 2 * nv * K;
    flops += K * ((2 * N + D) * D + 3 * D);
  }
  return 2.0 * flops;
}

}  // namespace muvla::model
