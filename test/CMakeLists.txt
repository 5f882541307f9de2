# muvla_add_test(name SOURCES... [LIBS...] [LABELS...] [TIMEOUT s])
#   Builds one GoogleTest binary `name` and registers it with ctest.
#   Labels: unit (fast, seconds), integration (end to end, < 3 min), slow, gpu.
#   test/<area>/<file>_test.cc tests src/<area>/<file>.cc.
function(muvla_add_test name)
  cmake_parse_arguments(ARG "" "TIMEOUT" "SOURCES;LIBS;LABELS" ${ARGN})
  add_executable(${name} ${ARG_SOURCES})
  target_link_libraries(${name} PRIVATE ${ARG_LIBS} GTest::gtest GTest::gtest_main muvla_warnings)
  target_compile_definitions(${name} PRIVATE MUVLA_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
  add_test(NAME ${name} COMMAND ${name})
  if(NOT ARG_LABELS)
    set(ARG_LABELS unit)
  endif()
  if(NOT ARG_TIMEOUT)
    set(ARG_TIMEOUT 300)
  endif()
  set_tests_properties(${name} PROPERTIES LABELS "${ARG_LABELS}" TIMEOUT ${ARG_TIMEOUT})
endfunction()

foreach(area core sim data model train eval cli)
  if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/${area}/CMakeLists.txt)
    add_subdirectory(${area})
  endif()
endforeach()
