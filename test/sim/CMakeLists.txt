# Simulator tests: registry sweep, leak test, controller, rendering (all CPU, OSMesa).
muvla_add_test(sim_registry_test SOURCES registry_test.cc LIBS muvla::sim LABELS unit TIMEOUT 120)
muvla_add_test(sim_leak_test SOURCES leak_test.cc LIBS muvla::sim LABELS unit TIMEOUT 120)
muvla_add_test(sim_controller_test SOURCES controller_test.cc LIBS muvla::sim LABELS unit TIMEOUT 60)
muvla_add_test(sim_render_test SOURCES render_test.cc LIBS muvla::sim LABELS unit TIMEOUT 60)
