# Eval layer tests (CPU, OSMesa): policies, rollout, benchmark JSON, collection, contact sheets.
muvla_add_test(eval_test SOURCES eval_test.cc LIBS muvla::eval LABELS unit TIMEOUT 120)
# Table 1 splits and table formatting (golden Markdown / CSV in testdata/).
muvla_add_test(eval_splits_test SOURCES splits_test.cc LIBS muvla::eval LABELS unit TIMEOUT 60)
muvla_add_test(eval_table_test SOURCES table_test.cc LIBS muvla::eval LABELS unit TIMEOUT 60)
# the paper's Table 1 as data (docs/data/paper/table1.json) and ours beside it
muvla_add_test(eval_paper_table_test SOURCES paper_table_test.cc LIBS muvla::eval LABELS unit
               TIMEOUT 60)
# Threaded evaluation == sequential evaluation (reference policies, MuJoCo, a tiny VLA).
muvla_add_test(eval_rollout_parallel_test SOURCES rollout_parallel_test.cc LIBS muvla::eval
               muvla::train muvla::sim LABELS unit TIMEOUT 300)
target_include_directories(eval_rollout_parallel_test PRIVATE ${PROJECT_SOURCE_DIR}/test/train)
# Instructions reach the actions: a small policy trained on two LiberoGoal tasks (~1 min).
muvla_add_test(eval_instruction_test SOURCES instruction_test.cc LIBS muvla::eval muvla::train
               muvla::sim LABELS integration TIMEOUT 600)
muvla_scale_timeouts()
