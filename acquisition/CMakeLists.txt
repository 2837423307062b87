# acquisition: the capture cycle (pedal -> microtome step -> settle -> capture),
# the session state machine, and crash-safe section storage with recovery.
find_package(nlohmann_json REQUIRED)
add_library(wood3d_acquisition
  # -- pedal and cycle
  src/press_detector.cpp
  src/capture_cycle.cpp
  # -- storage
  src/storage.cpp
  src/session_store.cpp
  src/settings_json.cpp
  # -- the session state machine
  src/session.cpp
)
target_include_directories(wood3d_acquisition PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(wood3d_acquisition
  PUBLIC wood3d_hal nlohmann_json::nlohmann_json
  PRIVATE wood3d_warnings)
