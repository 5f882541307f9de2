# build_info.cc is generated at every build (the git commit; cmake/BuildCommit.cmake)
set(MUVLA_BUILD_INFO_CC ${CMAKE_CURRENT_BINARY_DIR}/build_info.cc)
add_custom_target(muvla_build_info
  COMMAND ${CMAKE_COMMAND} -DSRC=${PROJECT_SOURCE_DIR} -DOUT=${MUVLA_BUILD_INFO_CC}
          -P ${PROJECT_SOURCE_DIR}/cmake/BuildCommit.cmake
  BYPRODUCTS ${MUVLA_BUILD_INFO_CC}
  COMMENT "recording the git commit"
  VERBATIM)
muvla_add_library(core
  SOURCES error.cc files.cc image.cc json_file.cc log.cc observation.cc process.cc progress.cc safetensors.cc config.cc
          ${MUVLA_BUILD_INFO_CC}
  DEPS fmt::fmt nlohmann_json::nlohmann_json tomlplusplus::tomlplusplus PNG::PNG Threads::Threads)
add_dependencies(muvla_core muvla_build_info)
