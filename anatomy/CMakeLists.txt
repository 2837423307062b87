# anatomy: quantitative wood anatomy on label images (per-section 2D measures
# on a wall mask: porosity, lumens, wall thickness, Mork's index, vessels)
# and the 3D measures of a voxel volume (surface, thickness, Euler, anisotropy,
# box-counting dimension).
# Pure computation like pipeline/, but only base and OpenCV beneath it.
add_library(wood3d_anatomy
  src/section_measures.cpp
  src/lumen_scan.cpp
  src/local_thickness.cpp
  src/disc_tables.cpp
  src/disc_painter.cpp
  src/ring_profile.cpp
  src/coverage.cpp
  src/volume_measures.cpp
  src/distance_transform_3d.cpp
  src/box_counting.cpp
  src/voxel_volume.cpp
)
target_include_directories(wood3d_anatomy PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(wood3d_anatomy
  PUBLIC wood3d_base opencv_core
  PRIVATE opencv_imgproc wood3d_warnings)
# Per-pixel scans and the disc painting are the section's cost (bench_anatomy).
set_source_files_properties(src/lumen_scan.cpp src/local_thickness.cpp src/disc_painter.cpp
  src/volume_measures.cpp src/distance_transform_3d.cpp src/box_counting.cpp
  PROPERTIES COMPILE_OPTIONS "$<$<NOT:$<CONFIG:Debug>>:-O3;-fno-math-errno>")
