# aerograsp-studio: the Qt5 + VTK desktop authoring app.
find_package(Qt5 5.12 REQUIRED COMPONENTS Widgets Test)
find_package(VTK 9 REQUIRED COMPONENTS GUISupportQt InteractionStyle InteractionWidgets
  RenderingOpenGL2 RenderingCore CommonCore)

add_library(aerograsp_studio_lib STATIC
  studio_window.cc
  studio_window.h
  studio_common.cc
  studio_common.h
  view_panel.cc
  view_panel.h
  capture_panel.cc
  capture_panel.h
  build_panel.cc
  build_panel.h
  grasp_panel.cc
  grasp_panel.h
  verify_panel.cc
  verify_panel.h
  session.cc
  session.h
  options_form.cc
  options_form.h
  qt_progress.h
  ../build_summary.cc
  ../build_summary.h
  ../ground_truth.cc
  ../ground_truth.h
)
set_target_properties(aerograsp_studio_lib PROPERTIES AUTOMOC ON)
target_include_directories(aerograsp_studio_lib PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(aerograsp_studio_lib PUBLIC
  aerograsp_viewer aerograsp_modeling aerograsp_grasp aerograsp_runtime Qt5::Widgets)
target_compile_options(aerograsp_studio_lib PRIVATE ${AEROGRASP_WARNINGS})
vtk_module_autoinit(TARGETS aerograsp_studio_lib MODULES ${VTK_LIBRARIES})

aerograsp_add_executable(NAME aerograsp-studio SRCS main.cc LINK aerograsp_studio_lib)
install(TARGETS aerograsp-studio RUNTIME DESTINATION bin)

# Under Xvfb (scripts/test.sh); screenshots go to <build>/test-artifacts/.
aerograsp_add_test(NAME studio_test SRCS studio_test.cc
  LINK aerograsp_studio_lib aerograsp_synth Qt5::Test LABELS gui TIMEOUT 600 COST 35)
