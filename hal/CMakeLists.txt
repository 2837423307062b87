# hal: interfaces to hardware and time, and the one real clock. The real device
# backends (libcamera, V4L2, libgpiod) get their own subfolders and options.
add_library(wood3d_hal
  src/camera.cpp
  src/camera_settings.cpp
  src/output_line.cpp
  src/steady_clock.cpp
)
target_include_directories(wood3d_hal PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(wood3d_hal PUBLIC wood3d_base PRIVATE wood3d_warnings)
