# The Python module's tests (Debian's pytest), against the built module and the muvla binary.
# model_reference_case writes one TBPTT window of the C++ model for the PyTorch mirror's tests
# (test_torch_mirror.py) and race (bench/race_pytorch.py).
add_executable(model_reference_case reference_case.cc)
target_link_libraries(model_reference_case PRIVATE CLI11::CLI11 nlohmann_json::nlohmann_json
                      muvla::core muvla::model muvla::train muvla_warnings)
set(MUVLA_PYTHON_TEST_ENV "PYTHONPATH=${CMAKE_BINARY_DIR}/python" "MUVLA_BIN=$<TARGET_FILE:muvla>"
    "MUVLA_REFERENCE_CASE=$<TARGET_FILE:model_reference_case>"
    "MUVLA_SOURCE_DIR=${PROJECT_SOURCE_DIR}")
if(MUVLA_SANITIZE_ADDRESS)
  # the interpreter is not instrumented: the ASan runtime must be loaded first; CPython's own
  # allocations at exit are not ours to report
  # (with libstdc++ right after it: ASan's __cxa_throw interceptor must find the real one)
  execute_process(COMMAND ${CMAKE_CXX_COMPILER} -print-file-name=libasan.so
                  OUTPUT_VARIABLE MUVLA_LIBASAN OUTPUT_STRIP_TRAILING_WHITESPACE)
  execute_process(COMMAND ${CMAKE_CXX_COMPILER} -print-file-name=libstdc++.so.6
                  OUTPUT_VARIABLE MUVLA_LIBSTDCXX OUTPUT_STRIP_TRAILING_WHITESPACE)
  list(APPEND MUVLA_PYTHON_TEST_ENV "LD_PRELOAD=${MUVLA_LIBASAN}:${MUVLA_LIBSTDCXX}"
       "ASAN_OPTIONS=detect_leaks=0:halt_on_error=1")
endif()
add_test(NAME python_test
         COMMAND ${Python3_EXECUTABLE} -m pytest -q -p no:cacheprovider ${CMAKE_CURRENT_SOURCE_DIR})
set_tests_properties(python_test PROPERTIES LABELS integration TIMEOUT 300
                     ENVIRONMENT "${MUVLA_PYTHON_TEST_ENV}")
muvla_scale_timeouts()
