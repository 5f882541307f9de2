muvla_add_test(train_write_rule_test SOURCES write_rule_test.cc LIBS muvla::train muvla::sim)
muvla_add_test(train_trainer_test SOURCES trainer_test.cc LIBS muvla::train muvla::sim)
muvla_add_test(train_memory_learns_test SOURCES memory_learns_test.cc
               LIBS muvla::train muvla::sim muvla::eval LABELS integration TIMEOUT 900)
muvla_add_test(train_distributed_test SOURCES distributed_test.cc LIBS muvla::train muvla::sim
               LABELS integration TIMEOUT 300)
muvla_scale_timeouts()
