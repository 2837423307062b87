# base: the small library under everything (errors as values, images, logging).
add_library(wood3d_base
  src/status.cpp
  src/log.cpp
  src/file_util.cpp
  src/staged_directory.cpp
  src/png.cpp
  src/interrupt_guard.cpp
  src/text.cpp
)
target_include_directories(wood3d_base PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
find_package(ZLIB REQUIRED)
target_link_libraries(wood3d_base PRIVATE ZLIB::ZLIB wood3d_warnings)
