# Installation and the CMake package (find_package(aerograsp), targets aerograsp::...).
# The drone-side runtime library is added here by modeling/runtime.
include(GNUInstallDirs)
