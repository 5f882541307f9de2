# The Python module's tests (Debian's pytest), against the built module and the muvla binary.
add_test(NAME python_test
         COMMAND ${Python3_EXECUTABLE} -m pytest -q -p no:cacheprovider ${CMAKE_CURRENT_SOURCE_DIR})
set_tests_properties(python_test PROPERTIES LABELS integration TIMEOUT 300
  ENVIRONMENT "PYTHONPATH=${CMAKE_BINARY_DIR}/python;MUVLA_BIN=$<TARGET_FILE:muvla>;MUVLA_SOURCE_DIR=${PROJECT_SOURCE_DIR}")
muvla_scale_timeouts()
