# daemon: the `wood3d` command-line tool and the `wood3dd` daemon.
# The commands live in a library so the tests can call them directly.
find_package(PkgConfig REQUIRED)
pkg_check_modules(HTTPLIB REQUIRED IMPORTED_TARGET cpp-httplib)
add_library(wood3d_cli
  src/simulate_command.cpp
  src/json_forms.cpp
  src/process_command.cpp
  src/input_listing.cpp
  src/interrupt_guard.cpp
  src/previews.cpp
  src/report_json.cpp
  src/ctl_command.cpp
  src/mesh_command.cpp
  src/analyze_command.cpp
  src/phantom_command.cpp
  src/anatomy_command.cpp
)
target_include_directories(wood3d_cli PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(wood3d_cli
  PUBLIC wood3d_acquisition wood3d_sim wood3d_pipeline wood3d_mesh
  PRIVATE wood3d_anatomy nlohmann_json::nlohmann_json opencv_imgproc PkgConfig::HTTPLIB wood3d_warnings)

add_executable(wood3d src/wood3d_main.cpp)
target_link_libraries(wood3d PRIVATE wood3d_cli CLI11::CLI11 wood3d_warnings)

# wood3dd: the acquisition daemon. Its pieces are a library too, for the
# tests; toml++ (header-only, heavy) is compiled in daemon_config.cpp alone.
find_package(PkgConfig REQUIRED)
pkg_check_modules(SYSTEMD REQUIRED IMPORTED_TARGET libsystemd)
find_package(tomlplusplus QUIET)
add_library(wood3d_daemon
  src/daemon_config.cpp
  src/pipeline_worker.cpp
  src/station_daemon.cpp
  src/systemd_notify.cpp
  src/control_api.cpp
  src/control_server.cpp
  src/station_builder.cpp
  src/live_mesh.cpp
  src/preview_hub.cpp
)
target_include_directories(wood3d_daemon PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/src)
target_link_libraries(wood3d_daemon
  PUBLIC wood3d_cli wood3d_acquisition wood3d_sim wood3d_pipeline
  PRIVATE PkgConfig::SYSTEMD PkgConfig::HTTPLIB opencv_core opencv_imgproc opencv_imgcodecs wood3d_warnings)
# The operator's console (console/) that wood3dd serves unless [console]
# web_root says otherwise: the source tree's by default; a package sets the
# installed copy (share/wood3d/console).
set(WOOD3D_CONSOLE_DIR "${PROJECT_SOURCE_DIR}/console" CACHE PATH "the console's files wood3dd serves by default")
set_source_files_properties(src/daemon_config.cpp PROPERTIES
  COMPILE_DEFINITIONS "WOOD3D_CONSOLE_DIR=\"${WOOD3D_CONSOLE_DIR}\"")
# The real backends, where they were built.
if(TARGET wood3d_hal_gpiod)
  target_link_libraries(wood3d_daemon PRIVATE wood3d_hal_gpiod)
  target_compile_definitions(wood3d_daemon PRIVATE WOOD3D_HAVE_GPIOD)
endif()
if(TARGET wood3d_hal_libcamera)
  target_link_libraries(wood3d_daemon PRIVATE wood3d_hal_libcamera)
  target_compile_definitions(wood3d_daemon PRIVATE WOOD3D_HAVE_LIBCAMERA)
endif()
if(TARGET wood3d_hal_v4l2)
  target_link_libraries(wood3d_daemon PRIVATE wood3d_hal_v4l2)
  target_compile_definitions(wood3d_daemon PRIVATE WOOD3D_HAVE_V4L2)
endif()
if(TARGET tomlplusplus::tomlplusplus)
  target_link_libraries(wood3d_daemon PRIVATE tomlplusplus::tomlplusplus)
endif()

add_executable(wood3dd src/wood3dd_main.cpp)
target_link_libraries(wood3dd PRIVATE wood3d_daemon CLI11::CLI11 wood3d_warnings)
