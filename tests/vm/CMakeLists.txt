# The real backends on kernel virtual devices in a QEMU guest (run.sh).
# vm.guest boots the guest once (fixture "vm"); then one ctest case per
# conformance case and device, read from what the guest brought back:
#   vm.sim.*      the simulated backends, in the guest
#   vm.vivid.*    V4L2 on vivid            (gtest backend v4l2)
#   vm.vimc.*     libcamera on vimc        (gtest backend libcamera)
#   vm.gpiosim.*  libgpiod on gpio-sim     (gtest backend gpiod)
# plus vm.gpiosim.broken_debounce_is_caught and vm.daemon.{vimc,vivid}.
# Without the kernel packages (or qemu) every one of them reports SKIPPED
# with the reason.
if(CMAKE_CROSSCOMPILING)
  message(STATUS "wood3d: cross build: the QEMU guest tests (an amd64 guest) are not registered")
  return()
endif()
if(NOT (TARGET wood3d_hal_gpiod AND TARGET wood3d_hal_v4l2 AND TARGET wood3d_hal_libcamera))
  message(STATUS "wood3d: the QEMU guest tests need the libgpiod, V4L2 and libcamera backends; not registered")
  return()
endif()

add_executable(gpio_sim_tool gpio_sim_tool.cpp ../conformance/gpio_sim.cpp)
target_link_libraries(gpio_sim_tool PRIVATE wood3d_hal wood3d_warnings)
target_include_directories(gpio_sim_tool PRIVATE ../conformance)

set(WOOD3D_VM_OUT ${CMAKE_CURRENT_BINARY_DIR})
find_package(Python3 REQUIRED COMPONENTS Interpreter)
add_test(NAME vm.guest
  COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/run.sh --build-dir ${CMAKE_BINARY_DIR} --out ${WOOD3D_VM_OUT} --no-verdict)
# The guest has two virtual CPUs of its own: nothing else runs beside it, so
# that its timings (pulse widths) are its own.
# run.sh exits 77 (printing "SKIPPED: <reason>") without qemu or the kernel
# packages; every case below then reports skipped with that reason too.
set_tests_properties(vm.guest PROPERTIES FIXTURES_SETUP vm SKIP_RETURN_CODE 77 TIMEOUT 420 RUN_SERIAL ON)

set(check ${Python3_EXECUTABLE} ${CMAKE_CURRENT_SOURCE_DIR}/check_results.py)
add_test(NAME vm.gpiosim.broken_debounce_is_caught COMMAND ${check} broken ${WOOD3D_VM_OUT})
add_test(NAME vm.daemon.gpiosim_vimc_libcamera COMMAND ${check} daemon ${WOOD3D_VM_OUT} vimc 10)
add_test(NAME vm.daemon.gpiosim_vivid_v4l2 COMMAND ${check} daemon ${WOOD3D_VM_OUT} vivid 10)
set_tests_properties(vm.gpiosim.broken_debounce_is_caught vm.daemon.gpiosim_vimc_libcamera vm.daemon.gpiosim_vivid_v4l2
  PROPERTIES FIXTURES_REQUIRED vm SKIP_RETURN_CODE 77 LABELS vm)

# The per-case tests are listed from the conformance binary when ctest runs
# (as gtest_discover_tests does), so that they follow the suite's cases.
configure_file(vm_cases.cmake.in ${CMAKE_CURRENT_BINARY_DIR}/vm_cases.cmake.in.gen @ONLY)
file(GENERATE OUTPUT ${CMAKE_CURRENT_BINARY_DIR}/vm_cases.cmake
  INPUT ${CMAKE_CURRENT_BINARY_DIR}/vm_cases.cmake.in.gen)
set_property(DIRECTORY APPEND PROPERTY TEST_INCLUDE_FILES ${CMAKE_CURRENT_BINARY_DIR}/vm_cases.cmake)

# The Debian package: built and checked by lintian (package.deb), then
# installed and run under systemd in a Debian 12 guest (vm.package,
# tests/vm/package/run.sh; it boots the kernel vm.guest fetched).
add_test(NAME package.deb
  COMMAND bash ${PROJECT_SOURCE_DIR}/scripts/package.sh --build-dir ${CMAKE_BINARY_DIR} --out ${CMAKE_CURRENT_BINARY_DIR}/deb)
set_tests_properties(package.deb PROPERTIES FIXTURES_SETUP deb TIMEOUT 600 SKIP_RETURN_CODE 77)
add_test(NAME vm.package
  COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/package/run.sh --deb ${CMAKE_CURRENT_BINARY_DIR}/deb/wood3d_${PROJECT_VERSION}_amd64.deb
          --out ${CMAKE_CURRENT_BINARY_DIR}/package --tool $<TARGET_FILE:gpio_sim_tool>)
set_tests_properties(vm.package PROPERTIES FIXTURES_REQUIRED "deb;vm" SKIP_RETURN_CODE 77 TIMEOUT 900 RUN_SERIAL ON LABELS vm)
