muvla_add_library(core
  SOURCES error.cc files.cc image.cc log.cc observation.cc process.cc progress.cc safetensors.cc config.cc
  DEPS fmt::fmt nlohmann_json::nlohmann_json tomlplusplus::tomlplusplus PNG::PNG Threads::Threads)
