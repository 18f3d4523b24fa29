# End-to-end tests of the `aerograsp` program (scripts that run the real binary). COST: the
# test's Release seconds on this machine (see cmake/AerograspHelper.cmake).
aerograsp_add_script_test(NAME synth_cli_test SCRIPT tests/synth_cli_test.sh COST 2)
aerograsp_add_script_test(NAME build_cli_test SCRIPT tests/build_cli_test.sh COST 13)
aerograsp_add_script_test(NAME grasp_cli_test SCRIPT tests/grasp_cli_test.sh COST 20)
aerograsp_add_script_test(NAME output_guard_cli_test SCRIPT tests/output_guard_cli_test.sh COST 16)
aerograsp_add_script_test(NAME options_cli_test SCRIPT tests/options_cli_test.sh COST 10)
aerograsp_add_script_test(NAME bad_input_cli_test SCRIPT tests/bad_input_cli_test.sh COST 24)
aerograsp_add_script_test(NAME ros2_bag_cli_test SCRIPT tests/ros2_bag_cli_test.sh COST 31)
aerograsp_add_script_test(NAME live_cli_test SCRIPT tests/live_cli_test.sh COST 25)

# The drone runtime as an installed package: install, compile each installed header alone, build
# samples/runtime_consumer against it, run it on a small rendered capture. A `cmake -P` driver,
# not a script of the CLI, so it gets the helpers' test properties only.
if(AEROGRASP_BUILD_TESTS)
  add_test(NAME runtime_consumer_install_test
    COMMAND ${CMAKE_COMMAND}
      -DSOURCE_DIR=${PROJECT_SOURCE_DIR} -DBINARY_DIR=${PROJECT_BINARY_DIR}
      -DWORK_DIR=${PROJECT_BINARY_DIR}/runtime_consumer_test
      -DAEROGRASP=$<TARGET_FILE:aerograsp>
      -DWRITE_MODEL=$<TARGET_FILE:runtime_write_truth_model>
      -P ${PROJECT_SOURCE_DIR}/samples/runtime_consumer/consumer_test.cmake)
  _aerograsp_test_properties(runtime_consumer_install_test 600 2 install)
endif()
if(AEROGRASP_WITH_ROS1 AND AEROGRASP_BUILD_TESTS)
  aerograsp_add_script_test(NAME ros1_bag_cli_test SCRIPT tests/ros1_bag_cli_test.sh
    ARGS $<TARGET_FILE:ros1_bag_from_capture> TIMEOUT 900 COST 40)
endif()
