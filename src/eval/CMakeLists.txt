# muvla_eval: Policy interface, reference policies, rollout loop, benchmark protocol, results
# JSON, demonstration collection, contact sheets, Table 1 splits and table formatting, and the
# paper's Table 1 as data.
set(MUVLA_EVAL_SOURCES
  policies.cc
  rollout.cc
  benchmark.cc
  collect.cc
  contact_sheet.cc
  splits.cc
  table.cc
  paper_table.cc
)
muvla_add_library(eval SOURCES ${MUVLA_EVAL_SOURCES} DEPS muvla::core muvla::sim muvla::data)
# the trained-checkpoint policy: needs the model and the checkpoint reader (train layer)
target_sources(muvla_eval PRIVATE vla_policy.cc)
target_link_libraries(muvla_eval PUBLIC muvla::train)
