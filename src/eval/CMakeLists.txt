# muvla_eval: Policy interface, reference policies, rollout loop, benchmark protocol, results
# JSON, demonstration collection and contact sheets.
set(MUVLA_EVAL_SOURCES
  policies.cc
  rollout.cc
  benchmark.cc
  collect.cc
  contact_sheet.cc
)
muvla_add_library(eval SOURCES ${MUVLA_EVAL_SOURCES} DEPS muvla::core muvla::sim muvla::data)
