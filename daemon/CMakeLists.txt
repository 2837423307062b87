# daemon: the `wood3d` command-line tool (and, later, the `wood3dd` daemon).
# The commands live in a library so the tests can call them directly.
add_library(wood3d_cli
  src/simulate_command.cpp
  src/json_forms.cpp
  src/process_command.cpp
  src/input_listing.cpp
  src/interrupt_guard.cpp
  src/previews.cpp
  src/report_json.cpp
)
target_include_directories(wood3d_cli PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(wood3d_cli
  PUBLIC wood3d_acquisition wood3d_sim wood3d_pipeline
  PRIVATE nlohmann_json::nlohmann_json opencv_imgproc wood3d_warnings)

add_executable(wood3d src/wood3d_main.cpp)
target_link_libraries(wood3d PRIVATE wood3d_cli CLI11::CLI11 wood3d_warnings)
