set(MUVLA_MODEL_SOURCES model_placeholder.cc)
muvla_add_library(model SOURCES ${MUVLA_MODEL_SOURCES} DEPS muvla::core muvla_torch)
