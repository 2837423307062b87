# libFuzzer harnesses. With WOOD3D_FUZZ (clang, scripts/fuzz.sh) each links
# libFuzzer and the whole build carries ASan + UBSan; without it each gets a
# replay main and its committed corpus runs as a ctest regression test.
set(fuzz_nrrd_libs wood3d_pipeline)
set(fuzz_inp_libs wood3d_mesh)
set(fuzz_manifest_libs wood3d_acquisition)
set(fuzz_config_libs wood3d_daemon)
foreach(h nrrd inp manifest config)
  if(WOOD3D_FUZZ)
    add_executable(fuzz_${h} fuzz_${h}.cpp)
    target_link_options(fuzz_${h} PRIVATE -fsanitize=fuzzer)
  else()
    add_executable(fuzz_${h} fuzz_${h}.cpp replay_main.cpp)
    if(WOOD3D_BUILD_TESTS)
      add_test(NAME fuzz.replay.${h} COMMAND fuzz_${h} ${CMAKE_CURRENT_SOURCE_DIR}/corpus/${h})
    endif()
  endif()
  target_link_libraries(fuzz_${h} PRIVATE ${fuzz_${h}_libs} wood3d_warnings)
endforeach()
