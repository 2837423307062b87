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

# The real backends this build has, for the code that picks one (the daemon,
# the conformance tests): linked, and WOOD3D_HAVE_GPIOD, _V4L2 or _LIBCAMERA
# defined for each.
add_library(wood3d_hal_backends INTERFACE)

# A real device backend in its subfolder NAME: a library wood3d_hal_NAME on
# wood3d_hal, its sources in NAME/src, its headers in NAME/include.
function(wood3d_hal_backend name)
  cmake_parse_arguments(B "" "" "SOURCES;LIBS" ${ARGN})
  list(TRANSFORM B_SOURCES PREPEND ${name}/src/)
  add_library(wood3d_hal_${name} ${B_SOURCES})
  target_include_directories(wood3d_hal_${name} PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/${name}/include)
  target_link_libraries(wood3d_hal_${name} PUBLIC wood3d_hal PRIVATE ${B_LIBS} wood3d_warnings)
  string(TOUPPER ${name} have)
  target_link_libraries(wood3d_hal_backends INTERFACE wood3d_hal_${name})
  target_compile_definitions(wood3d_hal_backends INTERFACE WOOD3D_HAVE_${have})
endfunction()

# A backend on the pkg-config module of PACKAGE: built when the module is
# there, else a line says what to install.
function(wood3d_hal_pkg_backend name)
  cmake_parse_arguments(B "" "PACKAGE;MODULE;ROLE" "SOURCES" ${ARGN})
  string(TOUPPER ${B_PACKAGE} prefix)
  pkg_check_modules(${prefix} IMPORTED_TARGET ${B_MODULE})
  if(${prefix}_FOUND)
    wood3d_hal_backend(${name} SOURCES ${B_SOURCES} LIBS PkgConfig::${prefix})
  else()
    message(STATUS "${B_PACKAGE} not found: the ${B_ROLE} backend is not built (apt-get install ${B_PACKAGE}-dev)")
  endif()
endfunction()

# libgpiod 1.6 (v1 API): the pedal, the microtome and its step-complete line on
# a real GPIO chip. Built when the option is on and the package is there.
if(WOOD3D_WITH_LIBGPIOD)
  wood3d_hal_pkg_backend(gpiod PACKAGE libgpiod MODULE libgpiod>=1.5 ROLE GPIO SOURCES gpiod_lines.cpp)
endif()

# V4L2: raw ioctls, no library. The control mapping and pixel conversions
# come first (testable without a device); the streaming device follows.
if(WOOD3D_WITH_V4L2)
  find_package(JPEG REQUIRED)  # MJPEG frames (libjpeg62-turbo), in src/mjpeg_decoder.cpp only
  wood3d_hal_backend(v4l2 SOURCES v4l2_mapping.cpp mjpeg_decoder.cpp v4l2_camera.cpp LIBS JPEG::JPEG)
endif()

# libcamera 0.0.3: still capture at fixed controls, settings read back from
# each request's metadata; gamma, black and white applied in software.
if(WOOD3D_WITH_LIBCAMERA)
  wood3d_hal_pkg_backend(libcamera PACKAGE libcamera MODULE libcamera ROLE libcamera SOURCES libcamera_camera.cpp)
endif()
