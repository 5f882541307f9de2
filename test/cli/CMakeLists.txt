# CLI shell tests: run the built `muvla` binary and grep its reports (STYLE practice 6).
add_test(NAME cli_sim_test COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/sim_cli_test.sh $<TARGET_FILE:muvla>)
set_tests_properties(cli_sim_test PROPERTIES LABELS integration TIMEOUT 120)
