#include "model/vla.h"

#include <cmath>
#include <limits>

#include "core/error.h"
#include "model/inputs.h"
#include "model/tokenizer.h"

namespace muvla::model {

namespace {
LoraLinearOptions Lin(int64_t in, int64_t out, int64_t rank, double alpha, bool bias = true) {
  return LoraLinearOptions(in, out).bias(bias).rank(rank).alpha(alpha);
}
BlockOptions MakeBlockOptions(int64_t width, int64_t heads, int64_t mlp, int64_t rank, double alpha,
                              bool llama, double eps, double theta) {
  BlockOptions bo;
  bo.width = width;
  bo.heads = heads;
  bo.mlp_hidden = mlp;
  bo.lora_rank = rank;
  bo.lora_alpha = alpha;
  bo.llama = llama;
  bo.norm_eps = eps;
  bo.rope_theta = theta;
  return bo;
}
}  // namespace

VlaImpl::VlaImpl(const ModelConfig& c) : config_(c) {
  config_.Validate();
  const int64_t r = c.lora_rank, D = c.width, W = c.vit_width;
  const double a = c.lora_alpha;
  const int64_t patch_in = 3 * c.patch_size * c.patch_size;

  if (c.vit_stem == "conv") {
    vit_stem_ = register_module("vit_stem", torch::nn::ModuleList());
    int64_t in = 3;
    for (int out : c.conv_stem_channels()) {
      vit_stem_->push_back(torch::nn::Conv2d(
          torch::nn::Conv2dOptions(in, out, 3).stride(2).padding(1)));
      in = out;
    }
    vit_stem_->push_back(torch::nn::Conv2d(torch::nn::Conv2dOptions(in, W, 1)));
  } else {
    patch_embed_ = register_module("vit_patch_embed", LoraLinear(Lin(patch_in, W, r, a)));
  }
  vit_pos_ = register_parameter("vit_pos", torch::randn({c.patches_per_image(), W}) * 0.02);
  vit_blocks_ = register_module("vit_blocks", torch::nn::ModuleList());
  for (int i = 0; i < c.vit_layers; ++i)
    vit_blocks_->push_back(
        Block(MakeBlockOptions(W, c.vit_heads, c.vit_mlp, r, a, /*llama=*/false, 1e-6, 0)));
  vit_norm_ = register_module("vit_norm", torch::nn::LayerNorm(torch::nn::LayerNormOptions({W})));
  // projector (OFT "fused-gelu-mlp"): W -> 4W -> D -> D
  proj1_ = register_module("proj1", LoraLinear(Lin(W, 4 * W, r, a)));
  proj2_ = register_module("proj2", LoraLinear(Lin(4 * W, D, r, a)));
  proj3_ = register_module("proj3", LoraLinear(Lin(D, D, r, a)));
  if (c.keypoints > 0) {  // conv net (trained fully, no adapter), then the token MLP
    const int64_t ch = c.keypoint_channels;
    using torch::nn::Conv2dOptions;
    kp_conv1_ = register_module(
        "kp_conv1", torch::nn::Conv2d(Conv2dOptions(3, ch, 5).stride(c.keypoint_stride).padding(2)));
    kp_conv2_ = register_module("kp_conv2", torch::nn::Conv2d(Conv2dOptions(ch, ch, 3).padding(1)));
    kp_conv3_ = register_module("kp_conv3", torch::nn::Conv2d(Conv2dOptions(ch, c.keypoints, 3).padding(1)));
    kp_tok1_ = register_module("kp_tok1", LoraLinear(Lin(c.keypoint_inputs(), D, 0, a)));
    kp_tok2_ = register_module("kp_tok2", LoraLinear(Lin(D, D, 0, a)));
    // one id per (live camera, map); R3's first frame (a base-camera frame) shares camera 0's
    // ids plus one learned offset, so a perception stage without the first frame loads whole
    kp_id_ = register_parameter("kp_id", torch::randn({c.num_cameras * c.keypoints, D}) * 0.02);
    if (c.first_frame)
      kp_first_id_ = register_parameter("kp_first_id", torch::zeros({1, D}));
    kp_log_temp_ = register_parameter(
        "kp_log_temp", torch::full({c.keypoints}, std::log(double(c.keypoint_temperature))));
    kp_norm_ = register_module("kp_norm", RmsNorm(D, c.norm_eps));
  }
  // proprio projector: P -> D -> D (trained fully, no adapter)
  proprio1_ = register_module("proprio1", LoraLinear(Lin(c.proprio_dim, D, 0, a)));
  proprio2_ = register_module("proprio2", LoraLinear(Lin(D, D, 0, a)));
  embed_ = register_module("embed", torch::nn::Embedding(c.vocab_size, D));
  {
    torch::NoGradGuard g;
    embed_->weight.normal_(0.0, 0.02);
  }
  memory_init_ = register_parameter("memory_init", torch::randn({c.memory_tokens, D}) * c.memory_init_std);
  if (c.action_queries)
    action_query_ = register_parameter("action_query", torch::randn({c.action_tokens(), D}) * 0.02);
  blocks_ = register_module("blocks", torch::nn::ModuleList());
  for (int i = 0; i < c.layers; ++i) {
    Block b(MakeBlockOptions(D, c.heads, c.mlp_hidden, r, a, /*llama=*/true, c.norm_eps,
                             c.rope_theta));
    blocks_->push_back(b);
    block_list_.push_back(b);
  }
  final_norm_ = register_module("final_norm", RmsNorm(D, c.norm_eps));
  if (c.vision_norm) vision_norm_ = register_module("vision_norm", RmsNorm(D, c.norm_eps));
  // L1 head: MLPResNet (trained fully)
  const int64_t in = int64_t(c.action_dim) * D;
  const bool batch_norm = c.readout_norm == "batch";
  if (batch_norm)
    head_in_bn_ = register_module("head_in_norm", torch::nn::BatchNorm1d(in));
  else
    head_in_norm_ =
        register_module("head_in_norm", torch::nn::LayerNorm(torch::nn::LayerNormOptions({in})));
  head_in_ = register_module("head_in", LoraLinear(Lin(in, D, 0, a)));
  head_norms_ = register_module("head_norms", torch::nn::ModuleList());
  head_fcs_ = register_module("head_fcs", torch::nn::ModuleList());
  for (int i = 0; i < c.head_blocks; ++i) {
    head_norms_->push_back(torch::nn::LayerNorm(torch::nn::LayerNormOptions({D})));
    head_fcs_->push_back(LoraLinear(Lin(D, D, 0, a)));
  }
  head_out_norm_ = register_module("head_out_norm", torch::nn::LayerNorm(torch::nn::LayerNormOptions({D})));
  head_out_ = register_module("head_out", LoraLinear(Lin(D, c.action_dim, 0, a)));
  if (c.goal_head) {
    if (batch_norm)
      head_goal_bn_ = register_module("head_goal_norm", torch::nn::BatchNorm1d(D));
    else
      head_goal_norm_ =
          register_module("head_goal_norm", torch::nn::LayerNorm(torch::nn::LayerNormOptions({D})));
    head_goal1_ = register_module("head_goal1", LoraLinear(Lin(D, D, 0, a)));
    // goal_pointer: K logits over the object head's places instead of a position
    head_goal2_ = register_module("head_goal2", LoraLinear(Lin(D, c.goal_pointer ? c.object_slots : 3, 0, a)));
  }
  if (c.object_slots > 0) {
    if (c.keypoints > 0 && !c.object_tied_keypoints) {  // one MLP from all keypoints and the
      // proprio state to every place
      // (the live cameras' keypoints: a place is where an object is now, not in R3's first frame)
      head_obj1_ = register_module(
          "head_obj1", LoraLinear(Lin(2 * c.num_cameras * c.keypoints + D, D, 0, a)));
      head_obj2_ = register_module("head_obj2", LoraLinear(Lin(D, 3 * c.object_slots, 0, a)));
    } else {  // one MLP per slot from its (u, v) in every image and the proprio state
      if (!c.object_tied_keypoints) {  // the slot's (u, v) from scores over each image's tokens
        head_obj_norm_ = register_module(
            "head_obj_norm", torch::nn::LayerNorm(torch::nn::LayerNormOptions({D})));
        head_obj_score_ =
            register_module("head_obj_score", LoraLinear(Lin(D, c.object_slots, 0, a)));
        // patches are row-major: index = row·g + col
        const int64_t g = c.image_size / c.patch_size;
        torch::Tensor centre = CellCentres(g, torch::kFloat32);
        torch::Tensor u = centre.view({1, g}).expand({g, g});
        torch::Tensor v = centre.view({g, 1}).expand({g, g});
        grid_uv_ = torch::stack({u.reshape({-1}), v.reshape({-1})}, 1);  // a constant, not state
      }
      // the live cameras' (u, v), as above: the same shapes with and without R3's first frame
      head_obj1_ = register_module("head_obj1", LoraLinear(Lin(2 * c.num_cameras + D, D, 0, a)));
      head_obj2_ = register_module("head_obj2", LoraLinear(Lin(D, 3, 0, a)));
    }
  }
  if (c.goal_to_action)  // registered last: every other module keeps its initialisation
    head_goal_in_ = register_module(
        "head_goal_in", LoraLinear(Lin(3 + c.proprio_dim, c.action_dim * D, 0, a)));
  if (c.cue_classes > 0) {  // after goal_to_action, for the same reason
    head_cue_norm_ =
        register_module("head_cue_norm", torch::nn::LayerNorm(torch::nn::LayerNormOptions({D})));
    head_cue1_ = register_module("head_cue1", LoraLinear(Lin(D, D, 0, a)));
    head_cue2_ = register_module("head_cue2", LoraLinear(Lin(D, c.cue_classes, 0, a)));
  }
  if (c.goal_reads_memory) {  // after the cue head, for the same reason; zero: a no-op at first
    head_goal_mem_norm_ = register_module(
        "head_goal_mem_norm", torch::nn::LayerNorm(torch::nn::LayerNormOptions({D})));
    head_goal_mem_ = register_module(
        "head_goal_mem", LoraLinear(Lin(int64_t(c.memory_tokens) * D, D, 0, a)));
    torch::NoGradGuard no_grad;
    head_goal_mem_->weight.zero_();
    if (head_goal_mem_->bias.defined()) head_goal_mem_->bias.zero_();
  }
  ConfigureTrainable();
  set_compute(c.compute);
}

void VlaImpl::set_compute(const std::string& compute) {
  compute_ = ComputeDtype(compute);
  config_.compute = compute;
  // every linear, and the attention products of every block (backbone and ViT); modules(false):
  // the constructor calls this before the module is held by a shared_ptr
  for (const auto& child : modules(/*include_self=*/false)) {
    if (auto* lora = dynamic_cast<LoraLinearImpl*>(child.get())) lora->compute = compute_;
    if (auto* block = dynamic_cast<BlockImpl*>(child.get())) block->set_compute(compute_);
  }
}

int64_t VlaImpl::sequence_length(int64_t text_tokens) const {
  return config_.prefix_tokens() + config_.memory_tokens + text_tokens + config_.action_tokens() + 1;
}

torch::Tensor VlaImpl::InitialMemory(int64_t batch) const {
  return memory_init_.unsqueeze(0).expand({batch, config_.memory_tokens, config_.width});
}

torch::Tensor VlaImpl::EncodeImages(const torch::Tensor& images) {
  const int64_t B = images.size(0), N = images.size(1), S = config_.image_size,
                p = config_.patch_size, g = S / p;
  torch::Tensor x = (images.reshape({B * N, 3, S, S}) - 0.5) / 0.5;
  if (vit_stem_) {
    // (B·N, 3, S, S) -> stride-2 3×3 layers -> (B·N, W, g, g) -> (B·N, g·g, W)
    const size_t n = vit_stem_->size();
    for (size_t i = 0; i < n; ++i) {
      x = Conv2dIn(*vit_stem_[i]->as<torch::nn::Conv2dImpl>(), x, compute_);
      if (i + 1 < n) x = torch::gelu(x);
    }
    x = x.flatten(2).transpose(1, 2);
  } else {
    // (B·N, 3, g, p, g, p) -> (B·N, g, g, 3, p, p) -> (B·N, g·g, 3·p·p)
    x = x.reshape({B * N, 3, g, p, g, p}).permute({0, 2, 4, 1, 3, 5}).reshape({B * N, g * g, 3 * p * p});
    x = patch_embed_(x);
  }
  x = x + vit_pos_;
  for (const auto& blk : *vit_blocks_) x = blk->as<BlockImpl>()->forward(x, torch::Tensor());
  x = vit_norm_(x);
  x = proj3_(torch::gelu(proj2_(torch::gelu(proj1_(x)))));
  return x.reshape({B, N * g * g, config_.width});
}

void VlaImpl::set_hard_goal(bool on) {
  MUVLA_CHECK(!on || config_.goal_pointer,
              "hard goal decoding needs a goal pointer (model.goal_pointer = true)");
  hard_goal_ = on;
}

torch::Tensor VlaImpl::Keypoints(const torch::Tensor& images, torch::Tensor* log_probs) {
  const int64_t B = images.size(0), N = images.size(1), S = config_.image_size,
                C = config_.keypoints;
  torch::Tensor x = (images.reshape({B * N, 3, S, S}) - 0.5) / 0.5;
  torch::Tensor hid = torch::relu(Conv2dIn(
      *kp_conv2_, torch::relu(Conv2dIn(*kp_conv1_, x, compute_)), compute_));  // (B·N, ch, S/s, S/s)
  x = Conv2dIn(*kp_conv3_, hid, compute_);                                // (B·N, C, S/s, S/s)
  const int64_t h = x.size(2), w = x.size(3);
  x = x * kp_log_temp_.exp().view({1, C, 1, 1});
  torch::Tensor p = torch::softmax(x.flatten(2), 2).view({B * N, C, h, w});
  *log_probs = torch::log_softmax(x.flatten(2), 2).view({B, N, C, h, w});
  std::vector<torch::Tensor> out;
  out.push_back((p.sum(2) * CellCentres(w, p.options())).sum(-1).unsqueeze(-1));  // x: (B·N, C, 1)
  out.push_back((p.sum(3) * CellCentres(h, p.options())).sum(-1).unsqueeze(-1));  // y
  if (config_.keypoint_presence) {
    const double log_hw = std::log(double(h * w));
    out.push_back(((torch::log(std::get<0>(p.flatten(2).max(2))) + log_hw) / log_hw).unsqueeze(-1));
  }
  if (config_.keypoint_features)  // (B·N, C, h·w) × (B·N, h·w, ch)
    out.push_back(torch::matmul(p.flatten(2), hid.flatten(2).transpose(1, 2)));
  return torch::cat(out, -1).view({B, N, C, config_.keypoint_inputs()});
}

// config.readout_norm: LayerNorm over each vector, or BatchNorm over all leading dimensions
static torch::Tensor ReadoutNorm(torch::nn::LayerNorm& layer, torch::nn::BatchNorm1d& batch,
                                 const torch::Tensor& x) {
  if (layer) return layer(x);
  return batch(x.reshape({-1, x.size(-1)})).view(x.sizes());
}

torch::Tensor VlaImpl::Head(const torch::Tensor& x) {
  torch::Tensor h = torch::relu(head_in_(ReadoutNorm(head_in_norm_, head_in_bn_, x)));
  for (size_t i = 0; i < head_fcs_->size(); ++i) {
    auto* norm = head_norms_[i]->as<torch::nn::LayerNormImpl>();
    auto* fc = head_fcs_[i]->as<LoraLinearImpl>();
    h = h + torch::relu(fc->forward(norm->forward(h)));
  }
  return head_out_(head_out_norm_(h));
}

torch::Tensor VlaImpl::BuildMask(const torch::Tensor& text_len, int64_t text_tokens) const {
  const int64_t B = text_len.size(0), L = sequence_length(text_tokens);
  const int64_t before_text = config_.prefix_tokens() + config_.memory_tokens;
  auto dev = text_len.device();
  torch::Tensor ctx = (text_len.to(torch::kLong) + before_text).view({B, 1, 1});  // num_context_i
  torch::Tensor valid = ctx + config_.action_tokens() + 1;                      // unpadded length
  torch::Tensor rows = torch::arange(L, torch::TensorOptions().dtype(torch::kLong).device(dev)).view({1, L, 1});
  torch::Tensor cols = rows.view({1, 1, L});
  torch::Tensor blocked = cols >= valid;  // pad columns
  if (config_.mask_mode == MaskMode::kCustom) blocked = blocked | ((rows < ctx) & (cols >= ctx));
  torch::Tensor mask = torch::zeros({B, L, L}, torch::TensorOptions().dtype(torch::kFloat32).device(dev));
  mask.masked_fill_(blocked, -std::numeric_limits<float>::infinity());
  return mask.unsqueeze(1);
}

VlaOutput VlaImpl::forward(const VlaInput& in) {
  const ModelConfig& c = config_;
  const int64_t B = in.images.size(0), D = c.width, m = c.memory_tokens, HA = c.action_tokens();
  MUVLA_CHECK(in.images.dim() == 5 && in.images.size(1) == c.num_images() && in.images.size(2) == 3 &&
                  in.images.size(3) == c.image_size && in.images.size(4) == c.image_size,
              "Vla::forward: images must be (B, {}, 3, {}, {}), got {}", c.num_images(),
              c.image_size, c.image_size, Shape(in.images));
  MUVLA_CHECK(in.proprio.dim() == 2 && in.proprio.size(0) == B && in.proprio.size(1) == c.proprio_dim,
              "Vla::forward: proprio must be (B={}, {}), got {}", B, c.proprio_dim, Shape(in.proprio));
  MUVLA_CHECK(in.text.dim() == 2 && in.text.size(0) == B && in.text_len.dim() == 1 &&
                  in.text_len.size(0) == B,
              "Vla::forward: text must be (B={}, T) and text_len (B), got {} and {}", B,
              Shape(in.text), Shape(in.text_len));
  MUVLA_CHECK(in.memory.dim() == 3 && in.memory.size(0) == B && in.memory.size(1) == m &&
                  in.memory.size(2) == D,
              "Vla::forward: memory must be (B={}, m={}, D={}), got {}", B, m, D, Shape(in.memory));
  const int64_t T = in.text.size(1);
  MUVLA_CHECK(T >= 1, "Vla::forward: empty prompt");
  {
    auto lens = in.text_len.to(torch::kCPU);
    MUVLA_CHECK(lens.min().item<int64_t>() >= 1 && lens.max().item<int64_t>() <= T,
                "Vla::forward: text_len must be in [1, {}]", T);
  }
  auto fopts = torch::TensorOptions().dtype(memory_init_.scalar_type()).device(memory_init_.device());
  auto lopts = torch::TensorOptions().dtype(torch::kLong).device(memory_init_.device());

  // prefix: BOS | vision | proprio
  torch::Tensor bos = embed_->weight[Tokenizer::kBos].view({1, 1, D}).expand({B, 1, D});
  torch::Tensor vision = EncodeImages(in.images.to(fopts));
  if (vision_norm_) vision = vision_norm_(vision);
  torch::Tensor proprio = proprio2_(torch::gelu(proprio1_(in.proprio.to(fopts)))).unsqueeze(1);
  torch::Tensor keypoints, kp_tokens, out_presence;  // (B, N, C, 2), (B, N·C, D), (B, N, C)
  torch::Tensor kp_log_probs;                         // (B, N, C, h, w)
  if (kp_conv1_) {
    torch::Tensor features = Keypoints(in.images.to(fopts), &kp_log_probs);
    kp_tokens = kp_tok2_(torch::gelu(kp_tok1_(features))).reshape({B, c.keypoint_tokens(), D});
    torch::Tensor ids = kp_id_;
    if (kp_first_id_.defined())
      ids = torch::cat({kp_id_, kp_id_.slice(0, 0, c.keypoints) + kp_first_id_}, 0);
    kp_tokens = kp_norm_(kp_tokens + ids);
    keypoints = features.slice(3, 0, 2);
    if (c.keypoint_presence) out_presence = features.select(3, 2);
    vision = torch::cat({vision, kp_tokens}, 1);
  }

  // suffix (length T + H·A + 1): text at [0, n_i), action zeros at [n_i, n_i + HA), STOP at
  // n_i + HA, padding after
  const int64_t Ls = T + HA + 1;
  torch::Tensor j = torch::arange(Ls, lopts).view({1, Ls});
  torch::Tensor n = in.text_len.to(lopts).view({B, 1});
  torch::Tensor ids = torch::constant_pad_nd(in.text.to(lopts), {0, HA + 1}, Tokenizer::kPad);
  torch::Tensor text_mask = (j < n).unsqueeze(-1).to(fopts);
  torch::Tensor stop_mask = (j == n + HA).unsqueeze(-1).to(fopts);
  torch::Tensor suffix = embed_(ids) * text_mask +
                         embed_->weight[Tokenizer::kStop].view({1, 1, D}) * stop_mask;
  torch::Tensor action_pos = n + torch::arange(HA, lopts).view({1, HA});  // (B, HA) in suffix
  // placeholder inputs: the learned queries, or the caller's (tests); none = OFT's zeros
  torch::Tensor placeholders;
  if (action_query_.defined()) placeholders = action_query_.unsqueeze(0).expand({B, HA, D});
  if (in.action_inputs.defined()) {
    MUVLA_CHECK(in.action_inputs.dim() == 3 && in.action_inputs.size(0) == B &&
                    in.action_inputs.size(1) == HA && in.action_inputs.size(2) == D,
                "Vla::forward: action_inputs must be (B, {}, {}), got {}", HA, D,
                Shape(in.action_inputs));
    placeholders = in.action_inputs.to(fopts);
  }
  if (placeholders.defined())
    suffix = suffix.scatter(1, action_pos.unsqueeze(-1).expand({B, HA, D}), placeholders);

  torch::Tensor x = torch::cat({bos, vision, proprio, in.memory.to(fopts), suffix}, 1);
  torch::Tensor inputs = x;
  torch::Tensor mask = BuildMask(in.text_len.to(lopts), T).to(fopts);
  for (Block& blk : block_list_) x = blk->forward(x, mask);
  torch::Tensor hidden = final_norm_(x);

  VlaOutput out;
  const int64_t before_text = c.prefix_tokens() + m;
  out.memory = hidden.slice(1, c.prefix_tokens(), before_text) * c.memory_write_scale;
  // read-out: one position left of each action placeholder
  torch::Tensor read_idx = (action_pos + before_text - 1).unsqueeze(-1).expand({B, HA, D});
  torch::Tensor feats = hidden.gather(1, read_idx).reshape({B, c.chunk, c.action_dim * D});
  if (head_obj1_ && keypoints.defined() && !c.object_tied_keypoints) {
    const int64_t P = c.prefix_tokens();
    torch::Tensor live = keypoints.slice(1, 0, c.num_cameras);
    torch::Tensor feats = torch::cat({live.reshape({B, -1}), hidden.select(1, P - 1)}, -1);
    out.objects = head_obj2_(torch::gelu(head_obj1_(feats))).view({B, c.object_slots, 3});
    out.objects = out.objects.to(torch::kFloat32);
  } else if (head_obj1_) {  // per slot: its (u, v) in every image and the proprio token's state
    const int64_t K = c.object_slots, P = c.prefix_tokens(), N = c.num_images();
    torch::Tensor uv;  // (B, K, N, 2)
    if (c.object_tied_keypoints) {  // slot k is keypoint map k
      uv = keypoints.slice(2, 0, K).permute({0, 2, 1, 3});
    } else {  // expected patch centre under each slot's scores over an image's tokens
      // vision tokens sit at [1, 1 + N·np) image after image, the proprio token at prefix − 1
      const int64_t np = c.patches_per_image();
      torch::Tensor vis = hidden.slice(1, 1, 1 + N * np).reshape({B, N, np, D});
      // (B, N, np, K)
      torch::Tensor weights = torch::softmax(head_obj_score_(head_obj_norm_(vis)), 2);
      uv = torch::matmul(weights.transpose(2, 3), grid_uv_.to(weights.options()))
               .permute({0, 2, 1, 3});
    }
    out.object_keypoints = uv.to(torch::kFloat32);
    torch::Tensor self = hidden.select(1, P - 1).unsqueeze(1).expand({B, K, D});
    torch::Tensor live = uv.slice(2, 0, c.num_cameras);
    torch::Tensor feats = torch::cat({live.reshape({B, K, 2 * int64_t(c.num_cameras)}), self}, -1);
    out.objects = head_obj2_(torch::gelu(head_obj1_(feats))).to(torch::kFloat32);
  }
  torch::Tensor pooled;  // (B, D) the mean action-placeholder state: the goal and cue heads' input
  if (head_goal1_ || head_cue1_) {
    torch::Tensor act_idx = (action_pos + before_text).unsqueeze(-1).expand({B, HA, D});
    pooled = hidden.gather(1, act_idx).mean(1);
  }
  if (head_goal1_) {  // after the object head: goal_pointer reads its places
    torch::Tensor read = pooled;
    if (head_goal_mem_)  // goal_reads_memory: the memory this step read, token by token normalised
      read = read + head_goal_mem_(head_goal_mem_norm_(in.memory.to(fopts)).reshape({B, -1}));
    torch::Tensor z = ReadoutNorm(head_goal_norm_, head_goal_bn_, read);
    out.goal = head_goal2_(torch::gelu(head_goal1_(z))).to(torch::kFloat32);
    if (c.goal_pointer) {
      out.cue_logits = out.goal;
      out.goal_weights = torch::softmax(out.goal, 1);  // (B, K)
      if (hard_goal_) {  // the place of the most likely object
        const torch::Tensor k = out.goal_weights.argmax(1).view({B, 1, 1}).expand({B, 1, 3});
        out.goal = out.objects.detach().gather(1, k).squeeze(1);
      } else {
        out.goal = (out.goal_weights.unsqueeze(-1) * out.objects.detach()).sum(1);
      }
    }
  }
  if (head_cue1_)
    out.cue_logits =
        head_cue2_(torch::gelu(head_cue1_(head_cue_norm_(pooled)))).to(torch::kFloat32);
  if (head_goal_in_) {  // goal_to_action: the read-out of every chunk step gets [goal, proprio]
    torch::Tensor g = head_goal_in_(torch::cat({out.goal.to(fopts), in.proprio.to(fopts)}, 1));
    feats = feats + g.unsqueeze(1);
  }
  out.actions = Head(feats).to(torch::kFloat32);
  if (keypoints.defined()) out.keypoints = keypoints.to(torch::kFloat32);
  out.keypoint_log_probs = kp_log_probs;
  if (out_presence.defined()) out.keypoint_presence = out_presence.to(torch::kFloat32);
  out.hidden = hidden;
  out.inputs = inputs;
  out.context_length = n.view({B}) + before_text;
  return out;
}

void VlaImpl::ConfigureTrainable() {
  if (config_.lora_rank == 0) {
    for (auto& p : parameters()) p.set_requires_grad(true);
    return;
  }
  for (auto& item : named_parameters()) {
    const std::string& name = item.key();
    const bool adapter = name.find("lora_") != std::string::npos;
    const bool full = name.rfind("head_", 0) == 0 || name.rfind("proprio", 0) == 0 ||
                      name.rfind("kp_", 0) == 0 ||
                      name == "memory_init" || name == "action_query";
    item.value().set_requires_grad(adapter || full);
  }
}

void VlaImpl::MergeLora() {
  ForEachLora(*this, [](LoraLinearImpl& l) { l.Merge(); });
}

void VlaImpl::KeepAttention(bool keep) {
  for (Block& b : block_list_) b->keep_attention = keep;
}

std::vector<torch::Tensor> VlaImpl::LastAttention() const {
  std::vector<torch::Tensor> out;
  for (const Block& b : block_list_) out.push_back(b->last_attention);
  return out;
}

torch::Tensor ApplyReset(const torch::Tensor& memory, const torch::Tensor& is_first,
                         const torch::Tensor& memory_init_batch) {
  MUVLA_CHECK(memory.sizes() == memory_init_batch.sizes(),
              "ApplyReset: memory {} and M_init batch {} differ", Shape(memory),
              Shape(memory_init_batch));
  MUVLA_CHECK(is_first.dim() == 1 && is_first.size(0) == memory.size(0),
              "ApplyReset: is_first must be (B={}), got {}", memory.size(0), Shape(is_first));
  torch::Tensor sel = is_first.to(torch::kBool).to(memory.device()).view({-1, 1, 1});
  return torch::where(sel, memory_init_batch, memory);
}

}  // namespace muvla::model
