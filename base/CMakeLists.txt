# base: the small library under everything (errors as values, images, logging).
add_library(wood3d_base
  src/status.cpp
  src/log.cpp
  src/file_util.cpp
  src/staged_directory.cpp
)
target_include_directories(wood3d_base PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(wood3d_base PRIVATE wood3d_warnings)
