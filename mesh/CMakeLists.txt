# mesh: label volumes to finite element meshes, exporters, the CalculiX
# check. Pure computation like the rest of the pipeline; TetGen is reached
# only through src/tetgen_adapter.cpp, which contains its exceptions.
add_library(wood3d_mesh
  src/mesh.cpp
  # -- from labels to meshes
  src/label_grid.cpp
  src/resample.cpp
  src/components.cpp
  src/well_composed.cpp
  src/hex_mesher.cpp
  src/surface.cpp
  src/tetgen_adapter.cpp
  src/tet_mesher.cpp
  src/octree_mesher.cpp
  src/hex_boundary.cpp
  src/smoothing.cpp
  # -- one job of `wood3d mesh` and the console's ROI mesh
  src/mesh_job.cpp
  # -- files and quality
  src/export.cpp
  src/inp_writer.cpp
  src/cdb_writer.cpp
  src/msh_writer.cpp
  src/vtu_writer.cpp
  src/quality.cpp
  # -- the solver in the loop
  src/inp_reader.cpp
  src/analysis.cpp
)
target_include_directories(wood3d_mesh PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(wood3d_mesh PUBLIC wood3d_base wood3d_pipeline PRIVATE tet wood3d_warnings)
# The quality report's JSON and PNG histogram (src/quality.cpp).
target_link_libraries(wood3d_mesh PRIVATE nlohmann_json::nlohmann_json opencv_imgproc opencv_imgcodecs)
