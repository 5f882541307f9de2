// memory_toy LR [ITERS=400] [MEMORY_TOKENS=8]: the smallest recall problem through the real
// Vla at the synthetic-base size (configs/synthetic-base.toml's [model]: D = 128, 4 layers,
// ViT 64 wide, 32 px, 16 px patches), to
// separate "can this optimizer setting learn at all" from the data and the task.
// Each iteration is one TBPTT window of two steps on a fresh batch of 16:
//   step 1: the base camera shows a red, green or blue square at the centre;
//   step 2: both cameras are blank, so only the memory written at step 1 can tell the colour;
// the target of dim 0 is -1 / 0 / +1 by colour at both steps (dim 1 is +1), loss = mean L1
// over the two dims, one backward through the memory write. Prints every 50 iterations the
// dim-0 error at each step against predicting 0, and the spread of the vision tokens across
// the batch: a spread near 0 means the features collapsed to a constant (docs/RESULTS.md,
// "learning rate"). Deterministic (seed 0).
#include <cstdio>
#include <cstdlib>
#include <string>

#include "cli/run_config.h"
#include "core/error.h"
#include "core/process.h"
#include "model/vla.h"
#include "train/trainer.h"

namespace {

using namespace muvla;

int Run(double lr, int iters, int memory_tokens) {
  // the model sizes of the synthetic conditions, from their shared run file
  const model::ModelConfig c =
      cli::LoadRunConfig(std::string(MUVLA_SOURCE_DIR) + "/configs/synthetic-base.toml",
                         {"model.memory_tokens=" + std::to_string(memory_tokens)})
          .model;
  torch::manual_seed(0);
  model::Vla model(c);
  torch::optim::AdamW opt(model->parameters(), torch::optim::AdamWOptions(lr).weight_decay(0.01));
  const int64_t B = 16, H = c.chunk, vision = c.num_images() * c.patches_per_image();
  const torch::Tensor dims = torch::tensor({1.f, 1.f, 0.f, 0.f, 0.f, 0.f, 0.f});
  const torch::Tensor mask = torch::ones({B, H});
  const float background = 0.17f;
  for (int it = 0; it < iters; ++it) {
    const torch::Tensor colour = torch::randint(0, 3, {B}, torch::kLong);
    torch::Tensor target = torch::zeros({B, H, c.action_dim});
    target.select(2, 0).copy_((colour.to(torch::kFloat32) - 1.0f).unsqueeze(1).expand({B, H}));
    target.select(2, 1).fill_(1.0f);
    model::VlaInput in;
    in.images = torch::full({B, c.num_images(), 3, c.image_size, c.image_size}, background);
    for (int64_t b = 0; b < B; ++b) {
      torch::Tensor square = in.images[b][0].slice(1, 12, 20).slice(2, 12, 20);
      square.zero_();
      square[colour[b].item<int64_t>()].fill_(1.0f);
    }
    in.proprio = torch::zeros({B, c.proprio_dim});
    in.text = torch::full({B, 5}, 7, torch::kLong);
    in.text_len = torch::full({B}, 5, torch::kLong);
    in.memory = model->InitialMemory(B);
    model::VlaOutput first = model->forward(in);
    in.images = torch::full_like(in.images, background);
    in.memory = first.memory;
    model::VlaOutput second = model->forward(in);
    torch::Tensor loss = (train::MaskedL1(first.actions, target, mask, nullptr, dims) +
                          train::MaskedL1(second.actions, target, mask, nullptr, dims)) / 2;
    opt.zero_grad();
    loss.backward();
    opt.step();
    if (it % 50 == 0 || it == iters - 1) {
      auto err = [&](const torch::Tensor& a) {
        return (a.select(2, 0) - target.select(2, 0)).abs().mean().item<double>();
      };
      const double spread = first.inputs.slice(1, 1, 1 + vision).std(0).mean().item<double>();
      std::printf("it %4d  dim-0 error: step 1 (cue visible) %.3f, step 2 (from memory) %.3f, "
                  "predicting 0 %.3f  vision-token spread %.4f\n",
                  it, err(first.actions), err(second.actions),
                  target.select(2, 0).abs().mean().item<double>(), spread);
      std::fflush(stdout);
    }
  }
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  muvla::core::ConfigureProcess();
  if (argc < 2 || argc > 4) {
    std::fprintf(stderr, "usage: memory_toy LR [ITERS=400] [MEMORY_TOKENS=8]\n");
    return 2;
  }
  try {
    const double lr = std::atof(argv[1]);
    const int iters = argc > 2 ? std::atoi(argv[2]) : 400;
    const int memory_tokens = argc > 3 ? std::atoi(argv[3]) : 8;
    MUVLA_CHECK(lr > 0 && iters > 0 && memory_tokens >= 0,
                "LR and ITERS must be positive and MEMORY_TOKENS >= 0 (got '{}', {}, {})", argv[1],
                iters, memory_tokens);
    return Run(lr, iters, memory_tokens);
  } catch (const std::exception& e) {
    std::fprintf(stderr, "memory_toy: %s\n", e.what());
    return 1;
  }
}
