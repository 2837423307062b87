# acquisition: the capture cycle (pedal -> microtome step -> settle -> capture)
# and, later, the session state machine, section storage and recovery.
add_library(wood3d_acquisition
  # -- press detector
  src/press_detector.cpp
  src/capture_cycle.cpp
)
target_include_directories(wood3d_acquisition PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(wood3d_acquisition PUBLIC wood3d_hal PRIVATE wood3d_warnings)
