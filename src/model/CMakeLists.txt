# muvla_model: tokenizer, layers (LoRA, RMSNorm, RoPE, attention, blocks), the Vla, weight I/O.
muvla_add_library(model
  SOURCES config.cc tokenizer.cc layers.cc vla.cc weights.cc inputs.cc
  DEPS muvla::core muvla_torch)
if(MUVLA_USE_PCH)
  # for muvla's own targets only (an installed muvla does not make its users precompile
  # libtorch); by path, as a generator expression cannot hold <torch/torch.h>'s '>'
  find_file(MUVLA_TORCH_HEADER torch/torch.h PATHS ${TORCH_INCLUDE_DIRS} NO_DEFAULT_PATH REQUIRED)
  target_precompile_headers(muvla_model PUBLIC "$<BUILD_INTERFACE:${MUVLA_TORCH_HEADER}>")
endif()
