// ModelConfig: every size of the VLA is a value here (no constants inferred elsewhere). The
// default trains on 2 CPU cores; Llama7bConfig() gives the OpenVLA-OFT-sized shape.
// Torch-free so that configs can be read, printed and validated anywhere.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

namespace muvla::core { class Config; }

namespace muvla::model {

enum class MaskMode { kCustom, kFull };  // custom = memory-action guard; full = OFT bidirectional

struct ModelConfig {
  // vision: one ViT shared by every image (as OpenVLA), applied per camera
  int image_size = 32;          // S: model input side (frames are crop-resized to S×S)
  int patch_size = 8;           // S/patch_size patches per side
  int num_cameras = 2;          // N_img ("base", "wrist")
  bool first_frame = false;     // R3: the episode's first base frame as an extra image
  int vit_width = 64;
  int vit_layers = 2;
  int vit_heads = 4;
  int vit_mlp = 128;
  // How pixels become tokens: "patch" = ViT linear patch embedding; "conv" = log2(patch_size)
  // 3×3 stride-2 convolutions with GELU, then a 1×1 one to vit_width (Xiao et al. 2021, "Early
  // convolutions help transformers see better"): filters shared across positions, so an object
  // of a few pixels is detected wherever it falls in a patch (patch_size a power of 2).
  std::string vit_stem = "patch";
  // RMSNorm (learned gain, initially 1) on the projected vision tokens before the backbone.
  // From scratch, the projector's output is ~0.07 RMS while every backbone block adds ~0.3 of
  // nearly token-independent attention output, so after two layers the vision tokens no longer
  // say which patch holds what; at unit scale they do (docs/RESULTS.md, session 7; test
  // Trainer.ObjectHeadLearnsWhereASquareIs). A pretrained projector (OFT) is matched to its
  // LLM's embeddings instead.
  bool vision_norm = false;
  // Keypoint tokens (not in the paper; the from-scratch remedy of Levine et al. 2016, "End-to-End
  // Training of Deep Visuomotor Policies"): per image, a small convolutional net (5×5 with
  // stride keypoint_stride, 3×3, 3×3; ReLU; keypoint_channels wide, shared by every image) maps
  // the frame to C = keypoints feature maps; a spatial softmax per map gives its expected
  // image coordinates (x, y) ∈ [-1, 1]², and each becomes one token, Linear(2, D) → GELU →
  // Linear(D, D) plus a learned identity embedding per (image, map), RMS-normalised, placed after
  // the vision tokens. This ViT at our scale does not learn where a small object is, while these
  // keypoints learn it in ~100 steps (docs/RESULTS.md, session 8, `square_toy`). With
  // object_slots > 0 the object head reads these keypoints. 0 = off.
  int keypoints = 0;
  int keypoint_channels = 32;
  // The first conv's stride: the maps are image_size / keypoint_stride per side. 4 at 128 px
  // costs about what 2 costs at 64 px, while the first layer sees the frame at full resolution
  // (small shapes that a 64 px frame blurs into a few pixels). 1…5, so the 5×5 kernel covers
  // every pixel; it must divide image_size.
  int keypoint_stride = 2;
  // The spatial softmax multiplies each map by a learned per-map inverse temperature, initially
  // this value (Levine et al.'s α). A large one makes the untrained keypoints sit on the most
  // salient spots (high-contrast objects) instead of the image centre.
  float keypoint_temperature = 1.0f;
  // Also feed each keypoint token how peaked its map is, log(h·w·max p) / log(h·w) ∈ [0, 1]
  // (0 = a flat map: nothing fires; 1 = one pixel), so a token can say "colour k is not in
  // view" (e.g. during a cue) instead of only where its soft-argmax lands.
  bool keypoint_presence = false;
  // Also feed each keypoint token what is at its place: the conv net's last hidden layer
  // (keypoint_channels values) averaged under the map's softmax weights. With it a token says
  // "a red thing at (x, y)", so a query that knows the cued colour can find the token by content;
  // without it, only by learning which map fires on which colour.
  bool keypoint_features = false;
  // With object_slots > 0, the object head reads object k from keypoint map k alone (its (x, y)
  // in every image and the proprio token's state, through one MLP shared by the slots, the
  // token head's form below) instead of from all keypoints at once. Then the object loss tells
  // map k directly where object k is; without it one MLP must learn which map is which object
  // while the maps learn what to fire on. In square_toy (5 colours, one camera) it localises
  // all five in 200 iterations where the untied head stays at 0.165 dm; in RememberColor5 it
  // finds two or three of the five colours, like the untied head (docs/RESULTS.md, session 11).
  // Needs keypoints >= object_slots.
  bool object_tied_keypoints = false;
  // the width of a keypoint token's input: (x, y[, presence][, features])
  int keypoint_inputs() const {
    return 2 + (keypoint_presence ? 1 : 0) + (keypoint_features ? keypoint_channels : 0);
  }
  // backbone (Llama-style: RMSNorm, RoPE, SwiGLU, bidirectional multi-head attention)
  int width = 128;              // D
  int layers = 4;
  int heads = 4;
  int mlp_hidden = 344;         // SwiGLU hidden (≈ 8/3 D)
  float rope_theta = 10000.0f;
  float norm_eps = 1e-5f;
  int vocab_size = 256;         // word-level tokenizer capacity (ids beyond are <unk>)
  int max_text_tokens = 48;
  // action chunk
  int chunk = 8;                // H
  int action_dim = 7;           // A
  int proprio_dim = 7;          // P
  int head_blocks = 2;          // MLPResNet residual blocks
  // Action placeholder inputs: false = zero vectors (OpenVLA-OFT with a pretrained backbone,
  // vla-model.md §2.3); true = a learned (H·A, D) query embedding per placeholder (the spec's
  // from-scratch choice). Zero placeholders attend uniformly in layer 1 and start identical: a
  // from-scratch backbone then learns to ignore vision (docs/RESULTS.md, "the blind policy").
  bool action_queries = true;
  // Auxiliary goal head (training aid, not in the paper): LayerNorm → Linear(D, D) → GELU →
  // Linear(D, 3) on the mean of the action-placeholder hidden states, predicting the episode's
  // privileged goal position (TrainConfig::goal_loss_weight). The action head never reads it.
  bool goal_head = false;
  // goal_pointer: the goal head points at one of the object head's places instead of
  // regressing a position: its last layer gives K = object_slots logits, and the goal is
  // Σ_k softmax_k · objects_k with the places detached (so the goal loss trains which object,
  // never where the objects are). Needs goal_head and object_slots > 0.
  bool goal_pointer = false;
  // goal_to_action: the action head also reads the goal head's prediction and the proprio
  // state: Linear(3 + P, A·D) of [goal (dm), proprio] is added to every chunk step's read-out
  // before the MLPResNet, so the head can steer to the goal. Needs goal_head.
  bool goal_to_action = false;
  // goal_reads_memory: the goal head also reads the memory this step read (in.memory, m × D)
  // directly: LayerNorm(D) per token → Linear(m·D, D), added to the pooled action-placeholder
  // state before the head's norm. Zero-initialised, so a model loaded without it starts as
  // before. A read path for the pointer that does not need the action tokens to learn to attend
  // to memory first (docs/RESULTS.md, issue 25). Needs goal_head and memory_tokens > 0.
  bool goal_reads_memory = false;
  // Auxiliary cue head (training aid, not in the paper): C = cue_classes logits from the same
  // pooled action-placeholder states as the goal head (LayerNorm → Linear(D, D) → GELU →
  // Linear(D, C)), classifying the episode's cue (info.target, TrainConfig::cue_loss_weight) at
  // every step, so the action tokens learn to read the cue out of memory through the whole
  // episode, not only at the few steps that decide it. 0 = no head; with goal_pointer the
  // pointer's K logits serve as the cue logits instead (object k is candidate k).
  int cue_classes = 0;
  // How the action head and the goal head normalise what they read: "layer" = LayerNorm over
  // each read-out vector (OpenVLA-OFT's MLPResNet); "batch" = BatchNorm1d over the batch (and
  // chunk steps), with running statistics at evaluation. An experiment, not a remedy: in
  // bench/square_toy cue=1 the batch read-out reached the squares' mean at once but then never
  // bound the cue, and it slowed the object head, while the layer read-out bound it after a
  // ~400-iteration plateau (docs/RESULTS.md, session 10).
  // Training batches must hold more than one sample; under data parallelism each rank keeps its
  // own running statistics and rank 0's are saved.
  std::string readout_norm = "layer";
  // Auxiliary object head (training aid, not in the paper): a spatial soft-argmax keypoint head
  // for K = object_slots object identities (object k of a task, e.g. its k-th colour). Each
  // vision token's final-norm state scores every object (LayerNorm → Linear(D, K)); a softmax
  // over each image's tokens gives object k's expected patch-grid coordinates (u, v) ∈ [-1, 1]²
  // in that image; the coordinates of all images and the proprio token's state go through
  // Linear(2·N_img + D, D) → GELU → Linear(D, 3) to object k's world position
  // (TrainConfig::object_loss_weight). The grid position is given, so the tokens only have to
  // learn "object k is here": a local signal (docs/RESULTS.md, session 7: attention pooling of
  // the token states learned nothing). It needs no memory. Nothing else reads it. 0 = off.
  int object_slots = 0;
  // memory
  int memory_tokens = 8;        // m; 0 = memoryless baseline through the same code
  float memory_init_std = 0.02f;
  float memory_write_scale = 1.0f;
  MaskMode mask_mode = MaskMode::kCustom;
  // LoRA (rank 0 = train all weights; rank > 0 = freeze base linears, train adapters)
  int lora_rank = 0;
  float lora_alpha = 16.0f;
  // placement
  std::string dtype = "float32";  // float32 | bfloat16: the parameters and activations
  // The dtype of the products (every linear, convolution and attention product): "float32", or
  // "bfloat16" for mixed precision: parameters, activations, norms, softmax and the optimizer
  // stay in `dtype` and only the products round their operands to bfloat16 (AVX-512 BF16 on
  // this CPU, docs/PERFORMANCE.md). A run setting, not part of the weights: a checkpoint trained
  // either way loads and evaluates either way (`muvla eval --compute`).
  std::string compute = "float32";
  std::string device = "cpu";     // cpu | cuda | cuda:N

  // conv stem: output channels of its 3×3 layers (the last feeds the 1×1 to vit_width)
  std::vector<int> conv_stem_channels() const;
  int patches_per_image() const { return (image_size / patch_size) * (image_size / patch_size); }
  int num_images() const { return num_cameras + (first_frame ? 1 : 0); }
  int keypoint_tokens() const { return num_images() * keypoints; }
  // BOS + vision + keypoints + proprio: the fixed prefix before memory
  int prefix_tokens() const { return 1 + num_images() * patches_per_image() + keypoint_tokens() + 1; }
  int action_tokens() const { return chunk * action_dim; }

  void Validate() const;                 // throws core::Error naming the field
  std::string ToJson() const;            // every field
  static ModelConfig FromJson(const std::string& json, const std::string& source);
  // Reads the [model] table of a run file (unknown keys are reported by the Config).
  static ModelConfig FromConfig(const core::Config& config, const ModelConfig& base);
};

// The OpenVLA-OFT / μVLA size (Llama-2-7B backbone, m = 64, 224 px, 2 images), for GPU runs.
ModelConfig Llama7bConfig();

const char* MaskModeName(MaskMode mode);
MaskMode MaskModeFromName(const std::string& name);

}  // namespace muvla::model

namespace muvla::model {

// Multiply-add FLOPs (2 per MAC) of one forward pass for one sample with `text_tokens` prompt
// tokens: every linear (ViT per image, projector, proprio, backbone, head) plus attention
// scores and weighted sums. Norms, softmax and activations are not counted.
double ForwardFlops(const ModelConfig& config, int64_t text_tokens);

}  // namespace muvla::model
