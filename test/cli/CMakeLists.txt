# CLI shell tests: run the built `muvla` binary and grep its reports (STYLE practice 6).
add_test(NAME cli_sim_test COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/sim_cli_test.sh $<TARGET_FILE:muvla>)
set_tests_properties(cli_sim_test PROPERTIES LABELS integration TIMEOUT 120)
# eval --tasks, table, reproduce (tiny preset on DelayedCue3: a few seconds of training)
add_test(NAME cli_eval_test COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/eval_cli_test.sh $<TARGET_FILE:muvla>
         ${PROJECT_SOURCE_DIR})
set_tests_properties(cli_eval_test PROPERTIES LABELS integration TIMEOUT 300)
# released runs: release, check (and tampering), eval and reproduce from the release
add_test(NAME cli_release_test COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/release_cli_test.sh
         $<TARGET_FILE:muvla> ${PROJECT_SOURCE_DIR})
set_tests_properties(cli_release_test PROPERTIES LABELS integration TIMEOUT 300)
