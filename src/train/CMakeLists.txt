# muvla_train: write rules (TBPTT, EMA), the training loop, schedule, checkpoints and resume,
# data parallelism (c10d/Gloo when libgloo-dev is installed).
muvla_add_library(train
  SOURCES train_config.cc train_batch.cc loss_terms.cc trainer.cc distributed.cc
  DEPS muvla::core muvla::data muvla::model)
find_package(Gloo CONFIG QUIET)
if(Gloo_FOUND)
  set_source_files_properties(distributed.cc PROPERTIES COMPILE_DEFINITIONS USE_C10D_GLOO
                              SKIP_PRECOMPILE_HEADERS ON)
  target_link_libraries(muvla_train PUBLIC gloo)
else()
  message(STATUS "muvla: libgloo-dev not found, data parallelism disabled")
endif()
if(MUVLA_USE_PCH)
  target_precompile_headers(muvla_train REUSE_FROM muvla_model)
endif()
