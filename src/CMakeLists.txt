# One library per layer; dependencies point downwards only:
#   core <- sim, data <- model <- train <- eval <- diag, serve <- cli
# muvla_add_library(name SOURCES... DEPS...) is defined here for the layers.
function(muvla_add_library name)
  cmake_parse_arguments(ARG "" "" "SOURCES;DEPS" ${ARGN})
  add_library(muvla_${name} STATIC ${ARG_SOURCES})
  add_library(muvla::${name} ALIAS muvla_${name})
  # headers "core/error.h" etc.: src/ when built, include/muvla/ when installed (cmake/MuvlaInstall.cmake)
  target_include_directories(muvla_${name} PUBLIC $<BUILD_INTERFACE:${PROJECT_SOURCE_DIR}/src>
                             $<INSTALL_INTERFACE:include/muvla>)
  set_target_properties(muvla_${name} PROPERTIES EXPORT_NAME ${name})
  target_link_libraries(muvla_${name} PUBLIC ${ARG_DEPS} PRIVATE muvla_warnings)
endfunction()

add_subdirectory(core)
add_subdirectory(sim)
add_subdirectory(data)
add_subdirectory(model)
add_subdirectory(train)
add_subdirectory(eval)
add_subdirectory(diag)
add_subdirectory(serve)
add_subdirectory(cli)
if(MUVLA_BUILD_PYTHON)
  add_subdirectory(python)
endif()
