# muvla_diag: how a trained policy uses its memory (the paper's RQ2/RQ3 analysis): recorded
# rollouts with interventions on the recurrent state, memory dynamics, attention rollout,
# sweeps, linear probes, costs, and the self-contained HTML report with its figures and videos
# (`muvla diagnose`).
set(MUVLA_DIAG_SOURCES
  svg.cc
  report.cc
  video.cc
  attention.cc
  recorder.cc
  diagnose.cc
  diagnostics/registry.cc
  diagnostics/sweep.cc
  diagnostics/memory_dynamics.cc
  diagnostics/attention.cc
  diagnostics/interventions.cc
  diagnostics/chunk_sweep.cc
  diagnostics/phase_sweep.cc
  diagnostics/colour_swap.cc
  diagnostics/linear_probe.cc
  diagnostics/cost.cc
  diagnostics/videos.cc
)
muvla_add_library(diag SOURCES ${MUVLA_DIAG_SOURCES} DEPS muvla::eval)
target_link_libraries(muvla_diag PRIVATE PkgConfig::MUVLA_FFMPEG)
