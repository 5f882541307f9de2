# muvla: recurrent-memory VLA policies and the MIKASA-Robo-VLA memory benchmark in MuJoCo.
cmake_minimum_required(VERSION 3.18)
project(muvla VERSION 0.1.0 LANGUAGES C CXX)

include(cmake/MuvlaOptions.cmake)
include(cmake/MuvlaDeps.cmake)

add_subdirectory(src)
include(cmake/MuvlaInstall.cmake)
if(MUVLA_BUILD_TESTS)
  enable_testing()
  add_subdirectory(test)
endif()
if(MUVLA_BUILD_BENCH)
  add_subdirectory(bench)
endif()
if(MUVLA_BUILD_FUZZ)
  add_subdirectory(fuzz)
endif()
