# the policy server: its message schema and its sessions and batching against the in-process policy
muvla_add_test(serve_server_test SOURCES server_test.cc LIBS muvla::serve)
muvla_scale_timeouts()
