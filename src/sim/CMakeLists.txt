# muvla_sim: Task interface, registry, procedural tasks, and the MuJoCo world + tasks.
set(MUVLA_SIM_SOURCES
  registry.cc
  tasks/delayed_cue/delayed_cue.cc
)
muvla_add_library(sim SOURCES ${MUVLA_SIM_SOURCES} DEPS muvla::core)
