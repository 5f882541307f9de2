# muvla_train: write rules (TBPTT, EMA), the training loop, schedule, checkpoints and resume.
muvla_add_library(train
  SOURCES train_config.cc trainer.cc
  DEPS muvla::core muvla::data muvla::model)
if(MUVLA_USE_PCH)
  target_precompile_headers(muvla_train REUSE_FROM muvla_model)
endif()
