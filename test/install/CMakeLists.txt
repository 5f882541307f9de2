# cmake --install, then the out-of-tree example and the Python package from the prefix. Not in a
# sanitized build: the exported targets do not carry -fsanitize, so the example could not link
# the instrumented libraries.
if(MUVLA_SANITIZE_ADDRESS OR MUVLA_SANITIZE_UNDEFINED)
  return()
endif()
add_test(NAME install_test COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/install_test.sh ${CMAKE_BINARY_DIR}
         ${PROJECT_SOURCE_DIR})
set_tests_properties(install_test PROPERTIES LABELS integration TIMEOUT 300)
muvla_scale_timeouts()
