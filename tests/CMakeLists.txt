# End-to-end tests of the `aerograsp` program (scripts that run the real binary).
add_test(NAME synth_cli_test COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/synth_cli_test.sh $<TARGET_FILE:aerograsp> WORKING_DIRECTORY ${PROJECT_SOURCE_DIR})
