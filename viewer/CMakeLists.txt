# VTK scene code of the studio (no Qt): model points, cameras, object frame, support plane,
# grippers, picking, cropping, the grasp orientation handle, the quality report's coverage sphere
# (which needs modeling/quality.h, hence aerograsp_modeling).
find_package(VTK 9 REQUIRED COMPONENTS
  CommonCore CommonDataModel CommonTransforms FiltersCore FiltersGeneral FiltersSources
  GUISupportQt InteractionStyle InteractionWidgets RenderingAnnotation RenderingCore
  RenderingLabel RenderingOpenGL2 IOImage)

aerograsp_add_library(NAME aerograsp_viewer
  SRCS scene.cc grasp_handle.cc coverage_sphere.cc scale_bar.cc
  PUBLIC_LINK aerograsp_grasp aerograsp_modeling ${VTK_LIBRARIES}
)
vtk_module_autoinit(TARGETS aerograsp_viewer MODULES ${VTK_LIBRARIES})

# Needs a display: run under xvfb-run (scripts/test.sh does).
aerograsp_add_test(NAME viewer_scene_test SRCS scene_test.cc LINK aerograsp_viewer
  LABELS gui TIMEOUT 120)
