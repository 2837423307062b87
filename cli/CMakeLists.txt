# cli: the `wood3d` command-line tool. Each command is a library function
# returning Status (so the tests call them directly); main dispatches.
find_package(PkgConfig REQUIRED)
pkg_check_modules(HTTPLIB REQUIRED IMPORTED_TARGET cpp-httplib)
add_library(wood3d_cli
  src/simulate_command.cpp
  src/process_command.cpp
  src/input_listing.cpp
  src/ctl_command.cpp
  src/mesh_command.cpp
  src/analyze_command.cpp
  src/phantom_command.cpp
  src/anatomy_command.cpp
  src/anatomy_input.cpp
  src/anatomy_stack.cpp
  src/anatomy_plots.cpp
)
target_include_directories(wood3d_cli PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/src)
target_link_libraries(wood3d_cli
  PUBLIC wood3d_report wood3d_acquisition wood3d_sim wood3d_pipeline wood3d_mesh
  PRIVATE wood3d_anatomy CLI11::CLI11 nlohmann_json::nlohmann_json opencv_imgproc PkgConfig::HTTPLIB wood3d_warnings)

add_executable(wood3d src/wood3d_main.cpp)
target_link_libraries(wood3d PRIVATE wood3d_cli CLI11::CLI11 wood3d_warnings)
target_include_directories(wood3d PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/src)
