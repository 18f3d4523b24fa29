# Finds Debian's ROS 1 bag storage library (librosbag-storage-dev) with the headers reading and
# writing sensor_msgs messages needs (libsensor-msgs-dev, libroscpp-core-dev). Debian's package
# config files for these do not work on their own (rosbag_storage.pc requires a pluginlib.pc that
# does not exist, the CMake files are catkin's), so the headers and libraries are found here.
#
# Defines RosbagStorage_FOUND and the imported target RosbagStorage::RosbagStorage.
# Installed with aerograsp's CMake package, whose config uses it when aerograsp::io reads ROS 1
# bags.

find_path(RosbagStorage_INCLUDE_DIR rosbag/bag.h)
find_path(RosbagStorage_SENSOR_MSGS_INCLUDE_DIR sensor_msgs/CameraInfo.h)
# rosbag/bag.h includes pluginlib, which includes class_loader, rcutils, rcpputils and
# ament_index_cpp, each under its own folder in Debian.
set(_rosbag_extra_dirs)
foreach(_pair
    "pluginlib;pluginlib/class_loader.hpp"
    "class_loader;class_loader/multi_library_class_loader.hpp"
    "rcutils;rcutils/types.h"
    "rcpputils;rcpputils/shared_library.hpp"
    "ament_index_cpp;ament_index_cpp/get_package_prefix.hpp")
  list(GET _pair 0 _name)
  list(GET _pair 1 _header)
  find_path(RosbagStorage_${_name}_INCLUDE_DIR ${_header} PATH_SUFFIXES ${_name})
  list(APPEND _rosbag_extra_dirs RosbagStorage_${_name}_INCLUDE_DIR)
endforeach()
find_library(RosbagStorage_LIBRARY rosbag_storage)
find_library(RosbagStorage_SERIALIZATION_LIBRARY roscpp_serialization)
find_library(RosbagStorage_ROSTIME_LIBRARY rostime)
find_library(RosbagStorage_CPP_COMMON_LIBRARY cpp_common)
find_library(RosbagStorage_CONSOLE_BRIDGE_LIBRARY console_bridge)
# Chunk decompression, to check a chunk's records before the library reads them.
find_path(RosbagStorage_ROSLZ4_INCLUDE_DIR roslz4/lz4s.h)
find_library(RosbagStorage_ROSLZ4_LIBRARY roslz4)
find_library(RosbagStorage_BZ2_LIBRARY bz2)

include(FindPackageHandleStandardArgs)
find_package_handle_standard_args(RosbagStorage
  REQUIRED_VARS RosbagStorage_LIBRARY RosbagStorage_INCLUDE_DIR
    RosbagStorage_SENSOR_MSGS_INCLUDE_DIR ${_rosbag_extra_dirs}
    RosbagStorage_SERIALIZATION_LIBRARY RosbagStorage_ROSTIME_LIBRARY
    RosbagStorage_CPP_COMMON_LIBRARY RosbagStorage_CONSOLE_BRIDGE_LIBRARY
    RosbagStorage_ROSLZ4_INCLUDE_DIR RosbagStorage_ROSLZ4_LIBRARY RosbagStorage_BZ2_LIBRARY)

if(RosbagStorage_FOUND AND NOT TARGET RosbagStorage::RosbagStorage)
  set(_rosbag_dirs ${RosbagStorage_INCLUDE_DIR} ${RosbagStorage_SENSOR_MSGS_INCLUDE_DIR}
    ${RosbagStorage_ROSLZ4_INCLUDE_DIR})
  foreach(_var ${_rosbag_extra_dirs})
    list(APPEND _rosbag_dirs ${${_var}})
  endforeach()
  list(REMOVE_DUPLICATES _rosbag_dirs)
  add_library(RosbagStorage::RosbagStorage INTERFACE IMPORTED)
  set_target_properties(RosbagStorage::RosbagStorage PROPERTIES
    INTERFACE_INCLUDE_DIRECTORIES "${_rosbag_dirs}"
    INTERFACE_LINK_LIBRARIES "${RosbagStorage_LIBRARY};${RosbagStorage_SERIALIZATION_LIBRARY};${RosbagStorage_ROSTIME_LIBRARY};${RosbagStorage_CPP_COMMON_LIBRARY};${RosbagStorage_CONSOLE_BRIDGE_LIBRARY};${RosbagStorage_ROSLZ4_LIBRARY};${RosbagStorage_BZ2_LIBRARY}")
endif()
mark_as_advanced(RosbagStorage_INCLUDE_DIR RosbagStorage_SENSOR_MSGS_INCLUDE_DIR
  ${_rosbag_extra_dirs} RosbagStorage_LIBRARY RosbagStorage_SERIALIZATION_LIBRARY
  RosbagStorage_ROSTIME_LIBRARY RosbagStorage_CPP_COMMON_LIBRARY
  RosbagStorage_CONSOLE_BRIDGE_LIBRARY RosbagStorage_ROSLZ4_INCLUDE_DIR RosbagStorage_ROSLZ4_LIBRARY
  RosbagStorage_BZ2_LIBRARY)
