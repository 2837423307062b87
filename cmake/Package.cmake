# The Debian package, by CPack's DEB generator: it packs what the install
# rules (cmake/Install.cmake) put down, from any build directory, native or
# cross (debhelper would want to run the build itself, with the target
# architecture's -dev packages installed, which the arm64 cross build cannot
# have: docs/bench-setup.md, "The package"). scripts/package.sh drives it:
# it sets the architecture and the Depends (dpkg-shlibdeps, with the
# sysroot for a cross build) and writes the changelog.
set(CPACK_GENERATOR DEB)
set(CPACK_PACKAGE_NAME wood3d)
set(CPACK_PACKAGE_VERSION ${PROJECT_VERSION})
set(CPACK_PACKAGE_CONTACT "wood3d maintainers <wood3d@example.org>")
set(CPACK_PACKAGE_DESCRIPTION_SUMMARY "acquisition-to-mesh appliance for serial microscope sections of wood")
# The synopsis is CPACK_PACKAGE_DESCRIPTION_SUMMARY; this is the long description.
set(CPACK_DEBIAN_PACKAGE_DESCRIPTION
  "A daemon (wood3dd, a systemd service) holds a microscope camera at fixed\n\
settings; each press of a foot pedal steps the microtome, captures the next\n\
section, stores it crash-safe and feeds an incremental pipeline that ends in\n\
hexahedral, tetrahedral and octree meshes for CalculiX/Abaqus, ANSYS, Gmsh and\n\
ParaView. Cameras through libcamera or V4L2, pedal and microtome on a GPIO\n\
chip (libgpiod); a simulated station runs without hardware. The command-line\n\
tool wood3d simulates, processes and meshes section series and controls the\n\
daemon.")
set(CPACK_DEBIAN_PACKAGE_SECTION science)
set(CPACK_DEBIAN_PACKAGE_PRIORITY optional)
set(CPACK_DEBIAN_PACKAGE_HOMEPAGE "https://example.org/wood3d")
set(CPACK_PACKAGING_INSTALL_PREFIX /usr)
set(CPACK_STRIP_FILES ON)
set(CPACK_DEBIAN_PACKAGE_SHLIBDEPS OFF)  # scripts/package.sh runs dpkg-shlibdeps (sysroot-aware)
set(CPACK_DEBIAN_PACKAGE_CONTROL_STRICT_PERMISSION ON)
set(CPACK_DEBIAN_PACKAGE_CONTROL_EXTRA
  ${PROJECT_SOURCE_DIR}/packaging/debian/postinst ${PROJECT_SOURCE_DIR}/packaging/debian/prerm
  ${PROJECT_SOURCE_DIR}/packaging/debian/postrm ${PROJECT_SOURCE_DIR}/packaging/debian/conffiles)
set(CPACK_OUTPUT_FILE_PREFIX ${PROJECT_BINARY_DIR}/packages)
include(CPack)
