find_package(SQLite3 REQUIRED)  # ROS 2 bags (ros2_bag.cc).
find_package(yaml-cpp REQUIRED)  # Checks calibration YAML before OpenCV parses it.
# ROS 1 bags (ros1_bag.cc): on by default where Debian's rosbag storage library is found; without
# it the reader says that this build has no ROS 1 support.
find_package(RosbagStorage QUIET)
option(AEROGRASP_WITH_ROS1 "Read ROS 1 bags (librosbag-storage-dev, libsensor-msgs-dev)"
  ${RosbagStorage_FOUND})
if(AEROGRASP_WITH_ROS1 AND NOT RosbagStorage_FOUND)
  message(FATAL_ERROR "AEROGRASP_WITH_ROS1 needs Debian's rosbag storage library "
    "(apt-get install librosbag-storage-dev libsensor-msgs-dev libroscpp-core-dev)")
endif()
if(AEROGRASP_WITH_ROS1)
  message(STATUS "ROS 1 bags: on (${RosbagStorage_LIBRARY})")
else()
  message(STATUS "ROS 1 bags: off (librosbag-storage-dev not found or AEROGRASP_WITH_ROS1=OFF)")
endif()

aerograsp_add_library(NAME aerograsp_io
  SRCS
    atomic_file.cc
    calibration.cc
    calibration_readers.cc
    capture.cc
    cbor.cc
    colmap_io.cc
    image_file.cc
    model.cc
    model_export.cc
    model_export_colmap.cc
    model_fields.cc
    model_io.cc
    options.cc
    output_guard.cc
    progress.cc
    rectify.cc
    ros1_bag.cc
    ros2_bag.cc
    ros_bag.cc
    text.cc
    units.cc
  PUBLIC_LINK
    ${OpenCV_LIBS}
    Eigen3::Eigen
    nlohmann_json::nlohmann_json
    Threads::Threads
  PRIVATE_LINK SQLite::SQLite3 yaml-cpp $<$<BOOL:${AEROGRASP_WITH_ROS1}>:RosbagStorage::RosbagStorage>
)
if(AEROGRASP_WITH_ROS1)
  target_compile_definitions(aerograsp_io PRIVATE AEROGRASP_HAVE_ROSBAG)
endif()

aerograsp_add_test(NAME io_options_test SRCS options_test.cc LINK aerograsp_io)
aerograsp_add_test(NAME io_calibration_test SRCS calibration_test.cc LINK aerograsp_io)
aerograsp_add_test(NAME io_capture_test SRCS capture_test.cc LINK aerograsp_io)
aerograsp_add_test(NAME io_colmap_io_test SRCS colmap_io_test.cc LINK aerograsp_io)
aerograsp_add_test(NAME io_model_io_test SRCS model_io_test.cc LINK aerograsp_io)
aerograsp_add_test(NAME io_rectify_test SRCS rectify_test.cc LINK aerograsp_io)
aerograsp_add_test(NAME io_output_guard_test SRCS output_guard_test.cc LINK aerograsp_io)
aerograsp_add_test(NAME io_atomic_file_test SRCS atomic_file_test.cc LINK aerograsp_io)
aerograsp_add_test(NAME io_image_file_test SRCS image_file_test.cc LINK aerograsp_io)
aerograsp_add_test(NAME io_ros2_bag_test SRCS ros2_bag_test.cc LINK aerograsp_io SQLite::SQLite3)
if(AEROGRASP_WITH_ROS1)
  aerograsp_add_test(NAME io_ros1_bag_test SRCS ros1_bag_test.cc
    LINK aerograsp_io RosbagStorage::RosbagStorage)
  # Writes a capture as a ROS 1 bag, for tests/ros1_bag_cli_test.sh.
  aerograsp_add_executable(NAME ros1_bag_from_capture TEST_TOOL
    SRCS testing/ros1_bag_from_capture.cc LINK aerograsp_io RosbagStorage::RosbagStorage)
endif()
