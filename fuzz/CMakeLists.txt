# libFuzzer targets (configure with -DMUVLA_BUILD_FUZZ=ON and CC=clang CXX=clang++), one per
# parser of outside input; scripts/fuzz builds them and runs each over its committed corpus:
#   scripts/fuzz --seconds 600        # every target, 10 minutes each (docs/FUZZING.md)
#   scripts/fuzz --seconds 5          # the smoke run of scripts/test
# The parser sources are compiled into each target itself, with coverage instrumentation and
# ASan/UBSan, so the regular muvla libraries stay uninstrumented (and no target needs libtorch
# or MuJoCo).
if(NOT CMAKE_CXX_COMPILER_ID MATCHES "Clang")
  message(FATAL_ERROR "MUVLA_BUILD_FUZZ needs clang (libFuzzer); got ${CMAKE_CXX_COMPILER_ID}")
endif()

set(MUVLA_FUZZ_FLAGS -fsanitize=fuzzer,address,undefined -fno-sanitize-recover=undefined
    -fno-omit-frame-pointer -g)

# muvla_fuzz_target(name HARNESS file SOURCES src/... LIBS ...)
function(muvla_fuzz_target name)
  cmake_parse_arguments(ARG "" "HARNESS" "SOURCES;LIBS" ${ARGN})
  list(TRANSFORM ARG_SOURCES PREPEND ${PROJECT_SOURCE_DIR}/src/)
  list(REMOVE_ITEM ARG_SOURCES ${PROJECT_SOURCE_DIR}/src/core/json_file.cc)
  add_executable(${name} ${ARG_HARNESS} ${ARG_SOURCES} ${PROJECT_SOURCE_DIR}/src/core/error.cc
                 ${PROJECT_SOURCE_DIR}/src/core/files.cc ${PROJECT_SOURCE_DIR}/src/core/json_file.cc)
  target_include_directories(${name} PRIVATE ${PROJECT_SOURCE_DIR}/src ${CMAKE_CURRENT_SOURCE_DIR})
  target_compile_options(${name} PRIVATE ${MUVLA_FUZZ_FLAGS})
  target_link_options(${name} PRIVATE ${MUVLA_FUZZ_FLAGS})
  target_link_libraries(${name} PRIVATE fmt::fmt nlohmann_json::nlohmann_json ${ARG_LIBS})
endfunction()

muvla_fuzz_target(fuzz_safetensors HARNESS safetensors_fuzz.cc SOURCES core/safetensors.cc)
muvla_fuzz_target(fuzz_episode HARNESS episode_fuzz.cc
  SOURCES data/episode.cc core/safetensors.cc core/image.cc core/observation.cc LIBS PNG::PNG)
muvla_fuzz_target(fuzz_run_config HARNESS run_config_fuzz.cc
  SOURCES cli/run_config.cc model/config.cc train/train_config.cc core/config.cc core/json_file.cc
  LIBS tomlplusplus::tomlplusplus)
muvla_fuzz_target(fuzz_checkpoint_json HARNESS checkpoint_json_fuzz.cc
  SOURCES model/config.cc train/train_config.cc data/stats.cc model/tokenizer.cc core/config.cc
          core/json_file.cc
  LIBS tomlplusplus::tomlplusplus)
muvla_fuzz_target(fuzz_results HARNESS results_fuzz.cc
  SOURCES eval/table.cc eval/paper_table.cc eval/splits.cc core/progress.cc core/log.cc)
muvla_fuzz_target(fuzz_release_manifest HARNESS release_manifest_fuzz.cc
  SOURCES cli/release_manifest.cc)
# presets name run files and tasks: the repository's configs/ is copied to a scratch directory,
# and the harness links a registry of task names (no MuJoCo)
muvla_fuzz_target(fuzz_preset HARNESS preset_fuzz.cc
  SOURCES cli/preset.cc cli/run_config.cc model/config.cc train/train_config.cc core/config.cc
          eval/splits.cc sim/task_util.cc
  LIBS tomlplusplus::tomlplusplus)
target_compile_definitions(fuzz_preset PRIVATE MUVLA_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
muvla_fuzz_target(fuzz_serve_request HARNESS serve_request_fuzz.cc SOURCES serve/protocol.cc)
target_compile_definitions(fuzz_serve_request PRIVATE MSGPACK_NO_BOOST MSGPACK_DEFAULT_API_VERSION=3)
