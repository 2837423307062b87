# pipeline: pure computation on images and volumes (OpenCV).
# Never includes hal or sim: it is fed plain images and can be tested from PNGs.
add_library(wood3d_pipeline
  src/image_io.cpp
  src/colour.cpp
  src/threshold.cpp
  src/phase_correlation.cpp
  src/lk_refiner.cpp
  src/registration.cpp
  src/deformation.cpp
  src/elastic.cpp
  src/lumens.cpp
  src/anomalies.cpp
  src/section_pipeline.cpp
  src/stages/resample.cpp
  src/stages/register.cpp
  src/stages/segment.cpp
  src/stages/continuity.cpp
  src/stages/append.cpp
  src/volume.cpp
  src/nrrd.cpp
  src/nrrd_reader.cpp
)
target_include_directories(wood3d_pipeline PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include
  # The stages of SectionPipeline (stages/*.h): private, and the pipeline tests'.
  PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/src)
find_package(ZLIB REQUIRED)
find_package(BZip2 REQUIRED)
target_link_libraries(wood3d_pipeline
  PUBLIC wood3d_base opencv_core
  PRIVATE opencv_imgproc opencv_imgcodecs ZLIB::ZLIB BZip2::BZip2 wood3d_warnings)

# The per-pixel loops of the colour, anomaly, lumen and refinement stages
# dominate a section's processing time (docs/pipeline.md): -O3 for them, as
# for the simulator's hot files.
set_source_files_properties(src/colour.cpp src/anomalies.cpp src/lumens.cpp src/lk_refiner.cpp
  src/deformation.cpp src/elastic.cpp
  PROPERTIES COMPILE_OPTIONS "$<$<NOT:$<CONFIG:Debug>>:-O3;-fno-math-errno>")
