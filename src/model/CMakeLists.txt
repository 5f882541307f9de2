# muvla_model: tokenizer, layers (LoRA, RMSNorm, RoPE, attention, blocks), the Vla, weight I/O.
muvla_add_library(model
  SOURCES config.cc tokenizer.cc layers.cc vla.cc weights.cc inputs.cc
  DEPS muvla::core muvla_torch)
if(MUVLA_USE_PCH)
  target_precompile_headers(muvla_model PUBLIC <torch/torch.h>)
endif()
