find_package(SQLite3 REQUIRED)  # ROS 2 bags (ros2_bag.cc).

aerograsp_add_library(NAME aerograsp_io
  SRCS
    atomic_file.cc
    calibration.cc
    calibration_readers.cc
    capture.cc
    image_file.cc
    model.cc
    model_io.cc
    options.cc
    output_guard.cc
    progress.cc
    rectify.cc
    ros2_bag.cc
    text.cc
    units.cc
  PUBLIC_LINK
    ${OpenCV_LIBS}
    Eigen3::Eigen
    nlohmann_json::nlohmann_json
    Threads::Threads
  PRIVATE_LINK SQLite::SQLite3
)

aerograsp_add_test(NAME io_options_test SRCS options_test.cc LINK aerograsp_io)
aerograsp_add_test(NAME io_calibration_test SRCS calibration_test.cc LINK aerograsp_io)
aerograsp_add_test(NAME io_capture_test SRCS capture_test.cc LINK aerograsp_io)
aerograsp_add_test(NAME io_model_io_test SRCS model_io_test.cc LINK aerograsp_io)
aerograsp_add_test(NAME io_rectify_test SRCS rectify_test.cc LINK aerograsp_io)
aerograsp_add_test(NAME io_output_guard_test SRCS output_guard_test.cc LINK aerograsp_io)
aerograsp_add_test(NAME io_atomic_file_test SRCS atomic_file_test.cc LINK aerograsp_io)
aerograsp_add_test(NAME io_image_file_test SRCS image_file_test.cc LINK aerograsp_io)
aerograsp_add_test(NAME io_ros2_bag_test SRCS ros2_bag_test.cc LINK aerograsp_io SQLite::SQLite3)
