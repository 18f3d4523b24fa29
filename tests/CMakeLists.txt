# End-to-end tests of the `aerograsp` program (scripts that run the real binary).
add_test(NAME synth_cli_test COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/synth_cli_test.sh $<TARGET_FILE:aerograsp> WORKING_DIRECTORY ${PROJECT_SOURCE_DIR})

# The drone runtime as an installed package: install, build samples/runtime_consumer against it,
# run it on a small rendered capture.
if(AEROGRASP_BUILD_TESTS)
  add_test(NAME runtime_consumer_install_test
    COMMAND ${CMAKE_COMMAND}
      -DSOURCE_DIR=${PROJECT_SOURCE_DIR} -DBINARY_DIR=${PROJECT_BINARY_DIR}
      -DWORK_DIR=${PROJECT_BINARY_DIR}/runtime_consumer_test
      -DAEROGRASP=$<TARGET_FILE:aerograsp>
      -DWRITE_MODEL=$<TARGET_FILE:runtime_write_truth_model>
      -P ${PROJECT_SOURCE_DIR}/samples/runtime_consumer/consumer_test.cmake)
  set_tests_properties(runtime_consumer_install_test PROPERTIES TIMEOUT 600 LABELS install)
endif()
add_test(NAME build_cli_test COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/build_cli_test.sh $<TARGET_FILE:aerograsp> WORKING_DIRECTORY ${PROJECT_SOURCE_DIR})
set_tests_properties(build_cli_test PROPERTIES TIMEOUT 600)
add_test(NAME grasp_cli_test COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/grasp_cli_test.sh $<TARGET_FILE:aerograsp> WORKING_DIRECTORY ${PROJECT_SOURCE_DIR})
add_test(NAME output_guard_cli_test COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/output_guard_cli_test.sh $<TARGET_FILE:aerograsp> WORKING_DIRECTORY ${PROJECT_SOURCE_DIR})
set_tests_properties(output_guard_cli_test PROPERTIES TIMEOUT 600)
add_test(NAME options_cli_test COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/options_cli_test.sh $<TARGET_FILE:aerograsp> WORKING_DIRECTORY ${PROJECT_SOURCE_DIR})
add_test(NAME bad_input_cli_test COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/bad_input_cli_test.sh $<TARGET_FILE:aerograsp> WORKING_DIRECTORY ${PROJECT_SOURCE_DIR})
set_tests_properties(bad_input_cli_test PROPERTIES TIMEOUT 600)
add_test(NAME ros2_bag_cli_test COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/ros2_bag_cli_test.sh $<TARGET_FILE:aerograsp> WORKING_DIRECTORY ${PROJECT_SOURCE_DIR})
set_tests_properties(ros2_bag_cli_test PROPERTIES TIMEOUT 600)
if(AEROGRASP_WITH_ROS1 AND AEROGRASP_BUILD_TESTS)
  add_test(NAME ros1_bag_cli_test COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/ros1_bag_cli_test.sh $<TARGET_FILE:aerograsp> $<TARGET_FILE:ros1_bag_from_capture> WORKING_DIRECTORY ${PROJECT_SOURCE_DIR})
  set_tests_properties(ros1_bag_cli_test PROPERTIES TIMEOUT 900)
endif()
