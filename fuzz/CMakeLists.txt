# libFuzzer targets (configure with -DMUVLA_BUILD_FUZZ=ON and CC=clang CXX=clang++).
#   cmake -S . -B build-fuzz -G Ninja -DMUVLA_BUILD_FUZZ=ON \
#         -DCMAKE_C_COMPILER=clang -DCMAKE_CXX_COMPILER=clang++
#   cmake --build build-fuzz --target fuzz_safetensors
#   build-fuzz/bin/fuzz_safetensors -max_total_time=60 fuzz/corpus/safetensors
# The parser sources are compiled into the target itself, with coverage instrumentation and
# ASan/UBSan, so the regular muvla_core library stays uninstrumented.
if(NOT CMAKE_CXX_COMPILER_ID MATCHES "Clang")
  message(FATAL_ERROR "MUVLA_BUILD_FUZZ needs clang (libFuzzer); got ${CMAKE_CXX_COMPILER_ID}")
endif()

set(MUVLA_FUZZ_FLAGS -fsanitize=fuzzer,address,undefined -fno-sanitize-recover=undefined
    -fno-omit-frame-pointer -g)

add_executable(fuzz_safetensors
  safetensors_fuzz.cc
  ${PROJECT_SOURCE_DIR}/src/core/safetensors.cc
  ${PROJECT_SOURCE_DIR}/src/core/error.cc
  ${PROJECT_SOURCE_DIR}/src/core/files.cc)
target_include_directories(fuzz_safetensors PRIVATE ${PROJECT_SOURCE_DIR}/src)
target_compile_options(fuzz_safetensors PRIVATE ${MUVLA_FUZZ_FLAGS})
target_link_options(fuzz_safetensors PRIVATE ${MUVLA_FUZZ_FLAGS})
target_link_libraries(fuzz_safetensors PRIVATE fmt::fmt nlohmann_json::nlohmann_json)
