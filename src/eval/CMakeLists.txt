# muvla_eval: Policy interface, rollout loop, benchmark protocol, results JSON.
set(MUVLA_EVAL_SOURCES eval_placeholder.cc)
muvla_add_library(eval SOURCES ${MUVLA_EVAL_SOURCES} DEPS muvla::core muvla::sim muvla::data)
