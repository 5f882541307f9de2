# CLI shell tests: run the built `muvla` binary and grep its reports (STYLE practice 6).
add_test(NAME cli_sim_test COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/sim_cli_test.sh $<TARGET_FILE:muvla>)
set_tests_properties(cli_sim_test PROPERTIES LABELS integration TIMEOUT 120)
# eval --tasks, table, reproduce (tiny preset on DelayedCue3: a few seconds of training)
add_test(NAME cli_eval_test COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/eval_cli_test.sh $<TARGET_FILE:muvla>
         ${PROJECT_SOURCE_DIR})
set_tests_properties(cli_eval_test PROPERTIES LABELS integration TIMEOUT 300)
# bad input, signals and a full disk: clear errors, non-zero exits, nothing lost
add_test(NAME cli_faults_test COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/faults_cli_test.sh
         $<TARGET_FILE:muvla> ${PROJECT_SOURCE_DIR})
set_tests_properties(cli_faults_test PROPERTIES LABELS integration TIMEOUT 300)
# collect, train, a multi-environment eval and reproduce killed at random points resume to the
# uninterrupted results
add_test(NAME cli_kill_test COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/kill_cli_test.sh
         $<TARGET_FILE:muvla> ${PROJECT_SOURCE_DIR})
set_tests_properties(cli_kill_test PROPERTIES LABELS integration TIMEOUT 400)
# released runs: release, check (and tampering), eval and reproduce from the release
add_test(NAME cli_release_test COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/release_cli_test.sh
         $<TARGET_FILE:muvla> ${PROJECT_SOURCE_DIR})
set_tests_properties(cli_release_test PROPERTIES LABELS integration TIMEOUT 300)
# the repository's released runs (models/): hashes, sizes, results, one query per model; their
# size over the git history; and the docs' tables against the released results they cite
add_test(NAME release_check COMMAND muvla release --check --models models
         WORKING_DIRECTORY ${PROJECT_SOURCE_DIR})
add_test(NAME release_history_test COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/release_history_test.sh
         ${PROJECT_SOURCE_DIR})
add_test(NAME docs_tables_check COMMAND muvla table --check-doc docs/RESULTS.md README.md
         WORKING_DIRECTORY ${PROJECT_SOURCE_DIR})
add_test(NAME release_presets_test COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/release_presets_test.sh
         $<TARGET_FILE:muvla> ${PROJECT_SOURCE_DIR})
set_tests_properties(release_check release_history_test docs_tables_check release_presets_test
                     PROPERTIES LABELS integration TIMEOUT 120)
# preset files: extends, the order of overrides, bad extends chains
muvla_add_test(cli_preset_test SOURCES preset_test.cc LIBS muvla_cli)
# every preset's init chain under the strict --init rule (a few seconds: models built, not trained)
muvla_add_test(cli_preset_init_test SOURCES preset_init_test.cc LIBS muvla_cli)
# the release manifest's schema: every field a reader uses, broken one at a time
muvla_add_test(cli_release_manifest_test SOURCES release_manifest_test.cc LIBS muvla_cli)
muvla_scale_timeouts()
