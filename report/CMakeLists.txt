# report: what both the `wood3d` tool and the daemon write about a run —
# transforms.json and report.json, the JSON forms of settings and
# disturbances, and the preview images.
add_library(wood3d_report
  src/json_forms.cpp
  src/report_json.cpp
  src/previews.cpp
)
target_include_directories(wood3d_report PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(wood3d_report
  PUBLIC wood3d_base wood3d_pipeline wood3d_acquisition wood3d_sim nlohmann_json::nlohmann_json
  PRIVATE opencv_imgproc wood3d_warnings)
