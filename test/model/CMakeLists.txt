muvla_add_test(model_layers_test SOURCES layers_test.cc LIBS muvla::model)
muvla_add_test(model_vla_test SOURCES vla_test.cc LIBS muvla::model)
muvla_add_test(model_tokenizer_test SOURCES tokenizer_test.cc LIBS muvla::model)
muvla_add_test(model_weights_test SOURCES weights_test.cc LIBS muvla::model)
