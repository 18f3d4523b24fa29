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

# The installed headers are derived, not listed: every header beside the sources of the three
# runtime libraries (io/, modeling/features/, modeling/runtime/; not their subfolders), except
# test headers (test_*.h, *_test.h), *_impl.h / *_internal.h, and headers whose opening comment
# says they are internal ("Internal to aerograsp_io (not installed)", "internal to
# aerograsp_runtime; not installed"). runtime_consumer_install_test compiles each installed header
# alone against the install prefix, so a header that includes one left out fails there.
function(_aerograsp_public_headers out dir)
  file(GLOB headers RELATIVE ${PROJECT_SOURCE_DIR} CONFIGURE_DEPENDS ${PROJECT_SOURCE_DIR}/${dir}/*.h)
  set(public)
  foreach(h ${headers})
    get_filename_component(name ${h} NAME)
    if(name MATCHES "^test_|_test\\.h$|_impl\\.h$|_internal\\.h$")
      continue()
    endif()
    file(READ ${PROJECT_SOURCE_DIR}/${h} head LIMIT 400)
    string(REGEX REPLACE "\n// *" " " head "${head}")
    if(head MATCHES "[Ii]nternal to aerograsp_[a-z]+[;, (]+not installed")
      continue()
    endif()
    list(APPEND public ${h})
  endforeach()
  set(${out} ${public} PARENT_SCOPE)
endfunction()
foreach(dir io modeling/features modeling/runtime)
  _aerograsp_public_headers(headers ${dir})
  install(FILES ${headers}
    DESTINATION ${CMAKE_INSTALL_INCLUDEDIR}/aerograsp/${dir} COMPONENT runtime)
endforeach()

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
