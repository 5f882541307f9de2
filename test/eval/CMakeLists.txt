# Eval layer tests (CPU, OSMesa): policies, rollout, benchmark JSON, collection, contact sheets.
muvla_add_test(eval_test SOURCES eval_test.cc LIBS muvla::eval LABELS unit TIMEOUT 120)
