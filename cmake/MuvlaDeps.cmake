# Third-party dependencies, all from Debian 12 packages (scripts/setup installs them).
find_package(Threads REQUIRED)
find_package(nlohmann_json 3 REQUIRED)
find_package(CLI11 REQUIRED)
find_package(fmt REQUIRED)
find_package(tomlplusplus REQUIRED)
find_package(PNG REQUIRED)
# the policy server: ZeroMQ (cppzmq-dev brings libzmq3-dev); msgpack-cxx is header-only
find_package(cppzmq REQUIRED)

# libtorch (Debian's libtorch-dev ships TorchConfig.cmake)
find_package(Torch REQUIRED)
# libtorch's exported flags add -D_GLIBCXX_USE_CXX11_ABI; keep them on the torch targets only.
add_library(muvla_torch INTERFACE)
target_link_libraries(muvla_torch INTERFACE ${TORCH_LIBRARIES})
target_include_directories(muvla_torch SYSTEM INTERFACE ${TORCH_INCLUDE_DIRS})

# MuJoCo 2.2.2 (libmujoco-dev) and one GL platform per process.
find_path(MUJOCO_INCLUDE_DIR mujoco/mujoco.h REQUIRED)
find_library(MUJOCO_LIBRARY mujoco REQUIRED)
add_library(muvla_mujoco INTERFACE)
target_include_directories(muvla_mujoco SYSTEM INTERFACE ${MUJOCO_INCLUDE_DIR})
target_link_libraries(muvla_mujoco INTERFACE ${MUJOCO_LIBRARY})

# FFmpeg's libraries (Debian's libav*-dev) for the diagnostics' mp4 videos (diag/video.h)
find_package(PkgConfig REQUIRED)
pkg_check_modules(MUVLA_FFMPEG REQUIRED IMPORTED_TARGET libavcodec libavformat libavutil libswscale)

if(MUVLA_BUILD_TESTS)
  find_package(GTest REQUIRED)
endif()
if(MUVLA_BUILD_BENCH)
  find_package(benchmark REQUIRED)
endif()
if(MUVLA_BUILD_PYTHON)
  # Debian's Python, where scripts/setup installs NumPy, pytest and pyzmq (a python3 earlier on the
  # PATH, e.g. pyenv's, has none of them); -DPython3_EXECUTABLE=... picks another
  if(NOT Python3_EXECUTABLE AND EXISTS /usr/bin/python3)
    set(Python3_EXECUTABLE /usr/bin/python3)
  endif()
  find_package(Python3 REQUIRED COMPONENTS Interpreter Development.Module)
  find_package(pybind11 CONFIG REQUIRED)
endif()
