set(MUVLA_TRAIN_SOURCES train_placeholder.cc)
muvla_add_library(train SOURCES ${MUVLA_TRAIN_SOURCES} DEPS muvla::core muvla::data muvla::model)
