muvla_add_library(data
  SOURCES episode.cc stats.cc augment.cc dataset.cc
  DEPS muvla::core)
