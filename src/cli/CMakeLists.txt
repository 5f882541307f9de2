# The `muvla` binary: main.cc plus one cmd_<name>.cc per subcommand (listed in commands.h).
file(GLOB MUVLA_CLI_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/cmd_*.cc)
add_library(muvla_cli STATIC ${MUVLA_CLI_SOURCES} doc_tables.cc preset.cc release.cc
            release_manifest.cc reproduce_train.cc run_config.cc train_runner.cc)
target_include_directories(muvla_cli PUBLIC $<BUILD_INTERFACE:${PROJECT_SOURCE_DIR}/src>
                           $<INSTALL_INTERFACE:include/muvla>)
set_target_properties(muvla_cli PROPERTIES EXPORT_NAME cli)
target_link_libraries(muvla_cli PUBLIC CLI11::CLI11 muvla::core muvla::sim muvla::data
                      muvla::eval muvla::diag muvla::serve muvla::train PRIVATE muvla_warnings)
add_executable(muvla main.cc)
target_link_libraries(muvla PRIVATE muvla_cli muvla_warnings ${CMAKE_DL_LIBS})
if(MUVLA_USE_PCH)
  target_precompile_headers(muvla_cli REUSE_FROM muvla_model)
endif()
