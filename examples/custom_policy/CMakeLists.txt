# A project of its own that uses an installed muvla (cmake --install): a C++ policy evaluated on a
# task under the benchmark protocol.
#   cmake -S examples/custom_policy -B /tmp/example -DCMAKE_PREFIX_PATH=<muvla's prefix>
#   cmake --build /tmp/example && /tmp/example/custom_policy RememberColor5-VLA-v0 10
cmake_minimum_required(VERSION 3.18)
project(muvla_custom_policy LANGUAGES CXX)
set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
find_package(muvla 0.1 REQUIRED)
add_executable(custom_policy main.cc)
target_link_libraries(custom_policy PRIVATE muvla::eval)
