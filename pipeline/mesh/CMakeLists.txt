# mesh: label volumes to finite element meshes, exporters, the CalculiX
# check. Pure computation like the rest of the pipeline; TetGen is reached
# only through src/tetgen_adapter.cpp, which contains its exceptions.
add_library(wood3d_mesh
  src/mesh.cpp
  src/label_grid.cpp
  src/resample.cpp
  src/components.cpp
  src/well_composed.cpp
  src/hex_mesher.cpp
  src/surface.cpp
  src/tetgen_adapter.cpp
  src/tet_mesher.cpp
  src/octree_mesher.cpp
  src/inp_reader.cpp
  src/analysis.cpp
)
target_include_directories(wood3d_mesh PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(wood3d_mesh PUBLIC wood3d_base wood3d_pipeline PRIVATE tet wood3d_warnings)
