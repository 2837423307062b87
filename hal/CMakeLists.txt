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

# libgpiod 1.6 (v1 API): the pedal, the microtome and its step-complete line on
# a real GPIO chip. Built when the option is on and the package is there.
if(WOOD3D_WITH_LIBGPIOD)
  pkg_check_modules(LIBGPIOD IMPORTED_TARGET libgpiod>=1.5)
  if(LIBGPIOD_FOUND)
    add_library(wood3d_hal_gpiod gpiod/src/gpiod_lines.cpp)
    target_include_directories(wood3d_hal_gpiod PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/gpiod/include)
    target_link_libraries(wood3d_hal_gpiod PUBLIC wood3d_hal PRIVATE PkgConfig::LIBGPIOD wood3d_warnings)
  else()
    message(STATUS "libgpiod not found: the GPIO backend is not built (apt-get install libgpiod-dev)")
  endif()
endif()

# V4L2: raw ioctls, no library. The control mapping and pixel conversions
# come first (testable without a device); the streaming device follows.
if(WOOD3D_WITH_V4L2)
  find_package(JPEG REQUIRED)  # MJPEG frames (libjpeg62-turbo), in src/mjpeg_decoder.cpp only
  add_library(wood3d_hal_v4l2 v4l2/src/v4l2_mapping.cpp v4l2/src/mjpeg_decoder.cpp v4l2/src/v4l2_camera.cpp)
  target_include_directories(wood3d_hal_v4l2 PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/v4l2/include)
  target_link_libraries(wood3d_hal_v4l2 PUBLIC wood3d_hal PRIVATE JPEG::JPEG wood3d_warnings)
endif()

# libcamera 0.0.3: still capture at fixed controls, settings read back from
# each request's metadata; gamma, black and white applied in software.
if(WOOD3D_WITH_LIBCAMERA)
  pkg_check_modules(LIBCAMERA IMPORTED_TARGET libcamera)
  if(LIBCAMERA_FOUND)
    add_library(wood3d_hal_libcamera libcamera/src/libcamera_camera.cpp)
    target_include_directories(wood3d_hal_libcamera PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/libcamera/include)
    target_link_libraries(wood3d_hal_libcamera PUBLIC wood3d_hal PRIVATE PkgConfig::LIBCAMERA wood3d_warnings)
  else()
    message(STATUS "libcamera not found: the libcamera backend is not built (apt-get install libcamera-dev)")
  endif()
endif()
