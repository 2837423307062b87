find_package(GTest REQUIRED)
include(GoogleTest)
# A cross build (cmake/toolchain-aarch64.cmake) lists each binary's cases when
# ctest runs, under the emulator, instead of after every link: the build does
# not wait on qemu-user.
if(CMAKE_CROSSCOMPILING)
  set(CMAKE_GTEST_DISCOVER_TESTS_DISCOVERY_MODE PRE_TEST)
endif()

# What a test script runs a program of the build by: the program itself, or
# in a cross build a wrapper that runs it under the emulator (qemu-user with
# the sysroot; cmake/toolchain-aarch64.cmake). Sets run_<target>.
function(wood3d_runner target)
  if(CMAKE_CROSSCOMPILING AND CMAKE_CROSSCOMPILING_EMULATOR)
    list(JOIN CMAKE_CROSSCOMPILING_EMULATOR " " emulator)
    set(path ${CMAKE_CURRENT_BINARY_DIR}/run/${target})
    file(GENERATE OUTPUT ${path}
      CONTENT "#!/bin/sh\nexec ${emulator} $<TARGET_FILE:${target}> \"$@\"\n"
      FILE_PERMISSIONS OWNER_READ OWNER_WRITE OWNER_EXECUTE GROUP_READ GROUP_EXECUTE WORLD_READ WORLD_EXECUTE)
    set(run_${target} ${path} PARENT_SCOPE)
  else()
    set(run_${target} $<TARGET_FILE:${target}> PARENT_SCOPE)
  endif()
endfunction()

# One test binary per layer keeps link times short on a 2-core machine.
function(wood3d_test name)
  cmake_parse_arguments(T "" "" "SOURCES;LIBS" ${ARGN})
  add_executable(${name} ${T_SOURCES})
  target_link_libraries(${name} PRIVATE ${T_LIBS} GTest::gtest GTest::gtest_main wood3d_warnings)
  # Each case is labelled with its binary: `ctest -L sim_tests` runs one layer
  # (scripts/cross-arm64.sh picks the layers it runs under qemu-user so).
  gtest_discover_tests(${name} DISCOVERY_TIMEOUT 60
    PROPERTIES ENVIRONMENT "WOOD3D_LOG=warning" LABELS ${name})
endfunction()

# base's tests (status, file_util, the PNG encoder against libpng) and hal's.
wood3d_test(base_hal_tests
  SOURCES
    base/status_test.cpp
    base/file_util_test.cpp
    base/png_test.cpp
    base/text_test.cpp
    hal/camera_settings_test.cpp
    hal/output_line_test.cpp
  LIBS wood3d_hal opencv_imgcodecs opencv_imgproc)

# One conformance suite per hal interface, run against every backend: the
# simulated ones here; real devices when named in the environment (the QEMU
# guest of the real-drivers work sets WOOD3D_CONFORMANCE_V4L2).
wood3d_test(conformance_tests
  SOURCES conformance/conformance_test.cpp conformance/sim_rigs.cpp conformance/gpio_sim.cpp
  LIBS wood3d_sim wood3d_acquisition)
# A debounce window of zero must make the suite fail (here on the simulated
# pedal; tests/vm shows the same on gpio-sim).
add_test(NAME conformance.broken_debounce_is_caught
  COMMAND conformance_tests --gtest_filter=Backends/EdgeConformance.EachBouncyPressIsExactlyOnePress/sim)
set_tests_properties(conformance.broken_debounce_is_caught PROPERTIES
  ENVIRONMENT "WOOD3D_CONFORMANCE_BREAK=debounce;WOOD3D_LOG=warning" WILL_FAIL ON)
target_link_libraries(conformance_tests PRIVATE wood3d_hal_backends)

if(TARGET wood3d_hal_libcamera)
  wood3d_test(libcamera_tests SOURCES hal/libcamera_test.cpp LIBS wood3d_hal_libcamera)
endif()
if(TARGET wood3d_hal_v4l2)
  wood3d_test(v4l2_tests SOURCES hal/v4l2_mapping_test.cpp LIBS wood3d_hal_v4l2 opencv_imgcodecs)
endif()
if(TARGET wood3d_hal_gpiod)
  wood3d_test(gpiod_tests SOURCES hal/gpiod_test.cpp LIBS wood3d_hal_gpiod)
endif()

wood3d_test(sim_tests
  SOURCES
    sim/virtual_clock_test.cpp
    sim/stage_test.cpp
    # -- gpio side
    sim/sim_pedal_test.cpp
    sim/sim_microtome_test.cpp
    # -- faults
    sim/faults_test.cpp
    # -- specimen and rendering
    support/render_helpers.cpp
    sim/specimen_test.cpp
    sim/renderer_test.cpp
    sim/pixel_exact_test.cpp
    sim/sim_camera_test.cpp
  LIBS wood3d_sim opencv_imgproc)

wood3d_test(acquisition_tests
  SOURCES
    # -- press detector
    acquisition/press_detector_test.cpp
    acquisition/capture_cycle_test.cpp
    acquisition/session_store_test.cpp
    acquisition/session_test.cpp
  LIBS wood3d_acquisition wood3d_sim opencv_imgcodecs)

wood3d_test(cli_tests
  SOURCES
    cli/simulate_command_test.cpp
    cli/process_command_test.cpp
    cli/anatomy_command_test.cpp
  LIBS wood3d_cli wood3d_anatomy opencv_imgcodecs opencv_imgproc)
# The plots' private header (cli/src/anatomy_plots.h).
target_include_directories(cli_tests PRIVATE ${PROJECT_SOURCE_DIR}/cli/src)

find_package(ZLIB REQUIRED)
find_package(BZip2 REQUIRED)
wood3d_test(pipeline_tests
  SOURCES
    pipeline/volume_nrrd_test.cpp
    pipeline/nrrd_reader_test.cpp
    pipeline/threshold_test.cpp
    pipeline/registration_test.cpp
    pipeline/elastic_test.cpp
    pipeline/section_pipeline_test.cpp
    pipeline/anomalies_test.cpp
    pipeline/stages_test.cpp
  LIBS wood3d_pipeline wood3d_sim opencv_imgproc ZLIB::ZLIB BZip2::BZip2)
# The stages' private headers (pipeline/src/stages/).
target_include_directories(pipeline_tests PRIVATE ${PROJECT_SOURCE_DIR}/pipeline/src)

# The meshers themselves (the exporters have their own binary).
wood3d_test(mesher_tests
  SOURCES
    mesh/voxel_mesh_test.cpp
    mesh/tet_mesh_test.cpp
    mesh/octree_mesh_test.cpp
    mesh/smoothing_test.cpp
  LIBS wood3d_mesh)

wood3d_test(mesh_tests
  SOURCES
    mesh/mesh_fixtures.cpp
    mesh/export_test.cpp
    mesh/quality_test.cpp
  LIBS wood3d_mesh nlohmann_json::nlohmann_json opencv_imgcodecs)

# The daemon's own parts (its private headers are on wood3d_daemon's path).
wood3d_test(daemon_tests
  SOURCES daemon/pipeline_worker_test.cpp daemon/control_api_test.cpp daemon/shipped_configs_test.cpp
          daemon/mesh_service_test.cpp
          daemon/tls_identity_test.cpp daemon/preview_grabber_test.cpp
  LIBS wood3d_daemon)
target_compile_definitions(daemon_tests PRIVATE WOOD3D_SOURCE_CONFIG_DIR="${PROJECT_SOURCE_DIR}/config"
  WOOD3D_PACKAGED_DEFAULT_CONFIG="${PROJECT_BINARY_DIR}/config/wood3dd.toml")

# The exports read back by independent readers: meshio (/usr/bin/python3),
# gmsh and ccx, all from scripts/install-deps.sh; a missing one fails the
# test. The helper also measures the streaming .inp writer
# (mesh_export_tool speed FILE NX NY NZ).
add_executable(mesh_export_tool mesh/mesh_export_tool.cpp mesh/mesh_fixtures.cpp)
target_link_libraries(mesh_export_tool PRIVATE wood3d_mesh wood3d_warnings)
wood3d_runner(mesh_export_tool)
wood3d_runner(wood3d)
wood3d_runner(wood3dd)
add_test(NAME mesh.export_readers
  COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/mesh/export_readers.sh ${run_mesh_export_tool}
          ${CMAKE_CURRENT_SOURCE_DIR}/mesh/check_exports.py)
set_tests_properties(mesh.export_readers PROPERTIES TIMEOUT 300)

# Phantom volumes meshed three ways and compressed in CalculiX: the axial
# modulus equals the solid fraction, in-plane moduli agree (also between the
# three mesh types in bending), components kept.
add_test(NAME mesh.mechanics
  COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/mesh/mesh_mechanics.sh ${run_wood3d}
          ${CMAKE_CURRENT_SOURCE_DIR}/mesh/check_mechanics.py)
set_tests_properties(mesh.mechanics PROPERTIES TIMEOUT 1800)

# `wood3d mesh` / `analyze` on other tools' files and on hostile ones.
add_test(NAME mesh.inputs
  COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/mesh/mesh_inputs.sh ${run_wood3d})
set_tests_properties(mesh.inputs PROPERTIES TIMEOUT 120)

# `wood3d mesh --smooth` on a phantom: the quality report holds the limit.
add_test(NAME mesh.smoothing
  COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/mesh/mesh_smoothing.sh ${run_wood3d})
set_tests_properties(mesh.smoothing PROPERTIES TIMEOUT 120)

# The installed command, end to end: exit codes, messages, byte-identical
# output for the same seed, nothing left behind on bad input.
add_test(NAME cli.simulate_end_to_end
  COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/cli/simulate_end_to_end.sh ${run_wood3d})
add_test(NAME cli.process_end_to_end
  COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/cli/process_end_to_end.sh ${run_wood3d})

# wood3dd end to end on the simulated station: presses, faults, bad configs;
# and twenty SIGKILLs across one session.
add_test(NAME daemon.session_end_to_end
  COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/daemon/daemon_session.sh ${run_wood3dd}
          ${PROJECT_SOURCE_DIR}/config/sim.toml ${CMAKE_CURRENT_SOURCE_DIR}/daemon/check_session.py ${run_wood3d})
add_test(NAME daemon.kill9_resume
  COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/daemon/kill9.sh ${run_wood3dd}
          ${PROJECT_SOURCE_DIR}/config/sim.toml ${CMAKE_CURRENT_SOURCE_DIR}/daemon/check_session.py 20)
add_test(NAME daemon.control_api
  COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/daemon/control_api.sh ${run_wood3dd} ${run_wood3d}
          ${PROJECT_SOURCE_DIR}/config/sim.toml)
# Beyond loopback: TLS only (skipped without a non-loopback address).
add_test(NAME daemon.control_tls
  COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/daemon/control_tls.sh ${run_wood3dd} ${run_wood3d}
          ${PROJECT_SOURCE_DIR}/config/sim.toml)
set_tests_properties(daemon.control_tls PROPERTIES SKIP_RETURN_CODE 77 TIMEOUT 300)
# A press always wins over the viewfinder (a viewer streaming, a real clock).
add_test(NAME daemon.viewfinder_press
  COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/daemon/viewfinder_press.sh ${run_wood3dd} ${PROJECT_SOURCE_DIR}/config/sim.toml)
set_tests_properties(daemon.viewfinder_press PROPERTIES TIMEOUT 120)
add_test(NAME daemon.check_config
  COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/daemon/check_config.sh ${run_wood3dd} ${PROJECT_SOURCE_DIR}/config)
add_test(NAME daemon.systemd_notify
  COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/daemon/systemd_notify.py ${run_wood3dd}
          ${PROJECT_SOURCE_DIR}/config/sim.toml ${PROJECT_BINARY_DIR}/config/wood3dd.service)
set_tests_properties(daemon.session_end_to_end daemon.check_config daemon.kill9_resume daemon.control_api daemon.systemd_notify
  PROPERTIES TIMEOUT 900)

# The operator's console in a real browser, driven by puppeteer-core from
# console/node_modules (scripts/install-deps.sh installs all): Debian's chromium
# headless, and the same script with --browser firefox in Debian's firefox-esr
# on an Xvfb display (docs/console.md). Without node the tests are there and
# fail, so that a machine without it cannot pass quietly; the Firefox one is
# skipped (77) only when firefox-esr is absent.
find_program(WOOD3D_NODE node)
foreach(browser chromium firefox)
  set(name daemon.console_browser)
  if(browser STREQUAL firefox)
    set(name daemon.console_firefox)
  endif()
  if(WOOD3D_NODE)
    add_test(NAME ${name}
      COMMAND ${WOOD3D_NODE} ${CMAKE_CURRENT_SOURCE_DIR}/console/console_test.mjs ${run_wood3dd} ${run_wood3d}
              ${PROJECT_SOURCE_DIR}/config/sim.toml ${PROJECT_SOURCE_DIR}/console ${CMAKE_CURRENT_BINARY_DIR}/console/${browser}
              --browser ${browser})
  else()
    add_test(NAME ${name} COMMAND sh -c "echo 'node not found: run scripts/install-deps.sh'; exit 1")
  endif()
  set_tests_properties(${name} PROPERTIES TIMEOUT 300 SKIP_RETURN_CODE 77)
endforeach()

# The scripted end-to-end tests (host tools beside the programs: python3,
# meshio, gmsh, ccx, curl): labelled, so that the arm64 build under qemu-user
# can run its unit suites alone (scripts/cross-arm64.sh, docs/arm64.md).
set_tests_properties(mesh.export_readers mesh.mechanics mesh.inputs mesh.smoothing
  cli.simulate_end_to_end cli.process_end_to_end
  daemon.session_end_to_end daemon.check_config daemon.kill9_resume daemon.control_api daemon.systemd_notify
  daemon.console_browser daemon.console_firefox daemon.viewfinder_press
  PROPERTIES LABELS script)

# The real backends on kernel virtual devices, in a QEMU guest (tests/vm/run.sh).
add_subdirectory(vm)

# Quantitative anatomy: per-section measures on drawn lattices with known
# answers and on the simulator's spruce and walnut against their generators.
wood3d_test(anatomy_tests
  SOURCES anatomy/lattice_test.cpp anatomy/sim_sections_test.cpp anatomy/volume_test.cpp
  LIBS wood3d_anatomy wood3d_sim opencv_imgproc)
