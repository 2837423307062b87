# sim: complete, deterministic (seeded) implementations of the hal interfaces —
# a procedural wood specimen with exact ground truth, a camera that renders its
# sections, a foot pedal, a microtome, and fault injection by wrappers.
# Depends on hal only: rendering is plain C++, fast enough without OpenCV.
add_library(wood3d_sim
  src/virtual_clock.cpp
  src/stage.cpp
  # -- gpio side: pedal, microtome, step sensor
  src/sim_pedal.cpp
  src/sim_microtome.cpp
  src/sim_step_sensor.cpp
  # -- fault injection wrappers
  src/faults.cpp
  # -- specimen and rendering
  src/specimen.cpp
  src/file_lattice.cpp
  src/lattice_builder.cpp
  src/spruce.cpp
  src/walnut.cpp
  src/honeycomb.cpp
  src/truth_volume.cpp
  src/distortion.cpp
  src/section_plan.cpp
  src/section_renderer.cpp
  src/defects.cpp
  src/sensor.cpp
  src/sim_camera.cpp
  src/sim_station.cpp
)
target_include_directories(wood3d_sim PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(wood3d_sim PUBLIC wood3d_hal PRIVATE wood3d_warnings)


# The per-pixel loops of rendering and exposure are the station's hot path
# (docs/benchmarks.md): -O3 lets g++ unswitch and vectorise them, which -O2's
# "very cheap" vectoriser does not, and without errno a square root is one
# instruction. Only these files, to keep the build lean.
set_source_files_properties(src/sensor.cpp src/section_renderer.cpp src/file_lattice.cpp src/walnut.cpp src/distortion.cpp
  PROPERTIES COMPILE_OPTIONS "$<$<NOT:$<CONFIG:Debug>>:-O3;-fno-math-errno>")
