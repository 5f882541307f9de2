# Google Benchmark programs (not tests): run them by hand, results go to docs/PERFORMANCE.md.
file(GLOB MUVLA_BENCH_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/bench_*.cc)
foreach(src ${MUVLA_BENCH_SOURCES})
  get_filename_component(name ${src} NAME_WE)
  add_executable(${name} ${src})
  target_link_libraries(${name} PRIVATE benchmark::benchmark muvla::core muvla::sim muvla::data
                        muvla::model muvla::train muvla::eval muvla_warnings ${CMAKE_DL_LIBS})
endforeach()

# Linear probes of a trained DelayedCue checkpoint (memory -> cue colour, read-out -> dx).
add_executable(probe_memory probe_memory.cc)
target_link_libraries(probe_memory PRIVATE muvla::core muvla::sim muvla::data muvla::model
                      muvla::train muvla::eval muvla_warnings ${CMAKE_DL_LIBS})

# Replays an eval trace's actions (optionally without rotation) to test why an arm is not static.
add_executable(replay_trace replay_trace.cc)
target_link_libraries(replay_trace PRIVATE muvla::core muvla::sim muvla_warnings ${CMAKE_DL_LIBS})

# Two-step recall through the real Vla: does an optimizer setting learn at all (docs/RESULTS.md).
add_executable(memory_toy memory_toy.cc)
target_link_libraries(memory_toy PRIVATE muvla_cli muvla::core muvla::model muvla::train
                      muvla_warnings ${CMAKE_DL_LIBS})
target_compile_definitions(memory_toy PRIVATE MUVLA_SOURCE_DIR="${PROJECT_SOURCE_DIR}")

# Locating one small square through the real Vla's object head (docs/RESULTS.md, session 8).
add_executable(square_toy square_toy.cc)
target_link_libraries(square_toy PRIVATE muvla_cli muvla::core muvla::model muvla::train
                      muvla_warnings ${CMAKE_DL_LIBS})
target_compile_definitions(square_toy PRIVATE MUVLA_SOURCE_DIR="${PROJECT_SOURCE_DIR}")

# A policy query op by op under libtorch's profiler (docs/PERFORMANCE.md, evaluation).
add_executable(profile_forward profile_forward.cc)
target_link_libraries(profile_forward PRIVATE muvla::core muvla::model muvla::train
                      muvla_warnings ${CMAKE_DL_LIBS})

# A training step op by op under libtorch's profiler (docs/PERFORMANCE.md, training).
add_executable(profile_train profile_train.cc)
target_link_libraries(profile_train PRIVATE muvla_cli muvla::core muvla::data muvla::model
                      muvla::train muvla_warnings ${CMAKE_DL_LIBS})
