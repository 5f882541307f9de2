# Simulator tests: registry sweep, leak test, controller, rendering (all CPU, OSMesa).
muvla_add_test(sim_registry_test SOURCES registry_test.cc LIBS muvla::sim LABELS unit TIMEOUT 240)
muvla_add_test(sim_leak_test SOURCES leak_test.cc LIBS muvla::sim LABELS unit TIMEOUT 120)
muvla_add_test(sim_controller_test SOURCES controller_test.cc LIBS muvla::sim LABELS unit TIMEOUT 60)
muvla_add_test(sim_render_test SOURCES render_test.cc LIBS muvla::sim LABELS unit TIMEOUT 60)
muvla_add_test(sim_physics_test SOURCES physics_test.cc LIBS muvla::sim LABELS unit TIMEOUT 60)
muvla_add_test(sim_libero_test SOURCES libero_test.cc LIBS muvla::sim LABELS unit TIMEOUT 180)
# Expert tuning tool (not a test): expert_probe TASK [EPISODES] [FIRST_SEED] [key=value ...]
add_executable(expert_probe expert_probe.cc)
target_link_libraries(expert_probe PRIVATE muvla::sim)
set_target_properties(expert_probe PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/bin)
muvla_scale_timeouts()
