muvla_add_test(core_files_test SOURCES files_test.cc LIBS muvla::core LABELS unit)
muvla_add_test(core_image_test SOURCES image_test.cc LIBS muvla::core LABELS unit)
muvla_add_test(core_config_test SOURCES config_test.cc LIBS muvla::core LABELS unit)
muvla_add_test(core_log_test SOURCES log_test.cc LIBS muvla::core LABELS unit)
muvla_add_test(core_safetensors_test SOURCES safetensors_test.cc LIBS muvla::core LABELS unit)
muvla_add_test(core_safetensors_mutation_test SOURCES safetensors_mutation_test.cc
               LIBS muvla::core LABELS unit)
muvla_add_test(core_json_file_test SOURCES json_file_test.cc LIBS muvla::core LABELS unit)
muvla_scale_timeouts()
