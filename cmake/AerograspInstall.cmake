# Installation and the CMake package (find_package(aerograsp), targets aerograsp::...).
#
# The drone-side runtime (component `runtime`): the libraries aerograsp_io, aerograsp_features and
# aerograsp_runtime (OpenCV, Eigen, nlohmann-json, SQLite, the rosbag storage library when
# found; no Ceres, Qt or VTK), their headers under
# include/aerograsp/ with the source tree's paths (io/..., modeling/...), and the package files
# under lib/cmake/aerograsp. A consumer writes
#   find_package(aerograsp REQUIRED)
#   target_link_libraries(app PRIVATE aerograsp::runtime)
# and includes "modeling/runtime/detector.h", "io/model_io.h", ...
# `cmake --install BUILD --component runtime --prefix PREFIX` installs only this part.
include(GNUInstallDirs)
include(CMakePackageConfigHelpers)

set(AEROGRASP_INSTALL_CMAKEDIR ${CMAKE_INSTALL_LIBDIR}/cmake/aerograsp)

set_target_properties(aerograsp_io PROPERTIES EXPORT_NAME io)
set_target_properties(aerograsp_features PROPERTIES EXPORT_NAME features)
set_target_properties(aerograsp_runtime PROPERTIES EXPORT_NAME runtime)
if(AEROGRASP_SANITIZE)
  # Sanitized static libraries need the sanitizer runtime in whatever links them.
  foreach(lib aerograsp_io aerograsp_features aerograsp_runtime)
    target_link_options(${lib} INTERFACE -fsanitize=${AEROGRASP_SANITIZE})
  endforeach()
endif()
install(TARGETS aerograsp_io aerograsp_features aerograsp_runtime
  EXPORT aerograspTargets
  ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR} COMPONENT runtime
  LIBRARY DESTINATION ${CMAKE_INSTALL_LIBDIR} COMPONENT runtime
  RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR} COMPONENT runtime)

install(FILES
    io/calibration.h io/capture.h io/colmap_io.h io/error.h io/matrix.h io/model.h
    io/model_export.h io/model_io.h io/options.h io/progress.h io/rectify.h
  DESTINATION ${CMAKE_INSTALL_INCLUDEDIR}/aerograsp/io COMPONENT runtime)
install(FILES modeling/features/features.h
  DESTINATION ${CMAKE_INSTALL_INCLUDEDIR}/aerograsp/modeling/features COMPONENT runtime)
install(FILES
    modeling/runtime/annotate.h modeling/runtime/arm.h modeling/runtime/detection_json.h
    modeling/runtime/detector.h modeling/runtime/detector_options.h
    modeling/runtime/pose_filter.h modeling/runtime/ros_json.h
    modeling/runtime/stereo_features.h modeling/runtime/stream_detector.h
  DESTINATION ${CMAKE_INSTALL_INCLUDEDIR}/aerograsp/modeling/runtime COMPONENT runtime)

install(EXPORT aerograspTargets
  NAMESPACE aerograsp::
  DESTINATION ${AEROGRASP_INSTALL_CMAKEDIR}
  COMPONENT runtime)
configure_package_config_file(
  ${PROJECT_SOURCE_DIR}/cmake/aerograspConfig.cmake.in
  ${PROJECT_BINARY_DIR}/aerograspConfig.cmake
  INSTALL_DESTINATION ${AEROGRASP_INSTALL_CMAKEDIR})
write_basic_package_version_file(
  ${PROJECT_BINARY_DIR}/aerograspConfigVersion.cmake
  VERSION ${PROJECT_VERSION}
  COMPATIBILITY SameMinorVersion)
install(FILES
    ${PROJECT_BINARY_DIR}/aerograspConfig.cmake
    ${PROJECT_BINARY_DIR}/aerograspConfigVersion.cmake
    ${PROJECT_SOURCE_DIR}/cmake/FindRosbagStorage.cmake
  DESTINATION ${AEROGRASP_INSTALL_CMAKEDIR}
  COMPONENT runtime)
