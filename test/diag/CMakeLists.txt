# Diag layer tests: figures (SVG), the report (HTML, headless Chromium), videos (mp4), the
# recorded rollouts, interventions, attention rollout and probes against slow references.
# Videos: encode synthetic frames, decode them back (libavformat), the atomic-write contract.
muvla_add_test(diag_video_test SOURCES video_test.cc LIBS muvla::diag PkgConfig::MUVLA_FFMPEG
               LABELS unit TIMEOUT 60)
# Figures (SVG) and the HTML report: structure, coordinates, escaping, paths, atomic writes.
muvla_add_test(diag_svg_test SOURCES svg_test.cc LIBS muvla::diag LABELS unit TIMEOUT 60)
muvla_add_test(diag_report_test SOURCES report_test.cc LIBS muvla::diag LABELS unit TIMEOUT 60)
# The report in headless Chromium: a sample report (every figure kind) passes check_report.py,
# a broken one (missing image, empty figure) fails naming both.
add_executable(diag_report_fixture report_fixture.cc)
target_link_libraries(diag_report_fixture PRIVATE muvla::diag muvla::core muvla_warnings)
add_test(NAME diag_report_browser_test
         COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/report_browser_test.sh
         $<TARGET_FILE:diag_report_fixture> ${CMAKE_CURRENT_SOURCE_DIR}/check_report.py)
set_tests_properties(diag_report_browser_test PROPERTIES LABELS integration TIMEOUT 300
                     SKIP_RETURN_CODE 77)
# The recorder, interventions, token groups and attention rollout against obvious references (a
# tiny trained VLA on the procedural DelayedCue task).
muvla_add_test(diag_recorder_test SOURCES recorder_test.cc LIBS muvla::diag muvla::train
               LABELS unit TIMEOUT 120)
target_include_directories(diag_recorder_test PRIVATE ${PROJECT_SOURCE_DIR}/test/train)
# `muvla diagnose` end to end on tiny checkpoints: every diagnostic, the report in Chromium,
# resuming, and refusing another question in the same directory.
muvla_add_test(diag_diagnose_test SOURCES diagnose_test.cc LIBS muvla::diag muvla::train
               LABELS integration TIMEOUT 300)
target_include_directories(diag_diagnose_test PRIVATE ${PROJECT_SOURCE_DIR}/test/train)
muvla_scale_timeouts()
