muvla_add_test(data_episode_test SOURCES episode_test.cc LIBS muvla::data muvla::core LABELS unit)
muvla_add_test(data_stats_test SOURCES stats_test.cc LIBS muvla::data muvla::core LABELS unit)
muvla_add_test(data_augment_test SOURCES augment_test.cc LIBS muvla::data muvla::core LABELS unit)
muvla_add_test(data_dataset_test SOURCES dataset_test.cc LIBS muvla::data muvla::core LABELS unit)
