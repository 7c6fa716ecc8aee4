# Builds dgor-gpu's C library with cargo and installs it as a CMake package:
#
#   cmake -S bindings/c -B build && cmake --build build && cmake --install build --prefix PREFIX
#
# installs PREFIX/include/dgor_gpu.h, PREFIX/lib/libdgor_gpu_c.so and libdgor_gpu_c.a, and
# PREFIX/lib/cmake/dgor_gpu/ (the package config), so that a project can
#
#   find_package(dgor_gpu REQUIRED)      # with -DCMAKE_PREFIX_PATH=PREFIX
#   target_link_libraries(app PRIVATE dgor_gpu::dgor_gpu)          # shared
#   target_link_libraries(app PRIVATE dgor_gpu::dgor_gpu_static)   # static, + system libs
#
# The build step runs `cargo rustc --release -p dgor-gpu-c` every time (cargo decides what is
# out of date) and records the system libraries the static library needs, as rustc reports
# them (`--print native-static-libs`). Always the release profile. Linux is what is tested.
cmake_minimum_required(VERSION 3.18)

# One version, Cargo.toml's.
file(STRINGS "${CMAKE_CURRENT_SOURCE_DIR}/Cargo.toml" _dgor_version_line REGEX "^version = ")
string(REGEX REPLACE "^version = \"([0-9]+\\.[0-9]+\\.[0-9]+)\".*" "\\1" _dgor_version
  "${_dgor_version_line}")
project(dgor_gpu VERSION ${_dgor_version} LANGUAGES C)

if(WIN32 OR APPLE)
  message(FATAL_ERROR "bindings/c's CMake package is written and tested for Linux only")
endif()

include(GNUInstallDirs)
include(CMakePackageConfigHelpers)

find_program(CARGO_EXECUTABLE cargo HINTS "$ENV{CARGO_HOME}/bin" "$ENV{HOME}/.cargo/bin" REQUIRED)
set(DGOR_GPU_CARGO_TARGET_DIR "${CMAKE_CURRENT_SOURCE_DIR}/../../target" CACHE PATH
  "cargo's target directory (the workspace's by default, so builds are shared)")

set(_dgor_release_dir "${DGOR_GPU_CARGO_TARGET_DIR}/release")
set(DGOR_GPU_SHARED_NAME "libdgor_gpu_c${CMAKE_SHARED_LIBRARY_SUFFIX}")
set(DGOR_GPU_STATIC_NAME "libdgor_gpu_c${CMAKE_STATIC_LIBRARY_SUFFIX}")
set(_dgor_native_libs_file "${CMAKE_CURRENT_BINARY_DIR}/dgor_gpuNativeLibs.cmake")

add_custom_target(dgor_gpu_cargo ALL
  COMMAND "${CMAKE_COMMAND}"
    "-DCARGO=${CARGO_EXECUTABLE}"
    "-DMANIFEST=${CMAKE_CURRENT_SOURCE_DIR}/Cargo.toml"
    "-DTARGET_DIR=${DGOR_GPU_CARGO_TARGET_DIR}"
    "-DNATIVE_LIBS_FILE=${_dgor_native_libs_file}"
    -P "${CMAKE_CURRENT_SOURCE_DIR}/cmake/cargo_build.cmake"
  BYPRODUCTS
    "${_dgor_release_dir}/${DGOR_GPU_SHARED_NAME}"
    "${_dgor_release_dir}/${DGOR_GPU_STATIC_NAME}"
    "${_dgor_native_libs_file}"
  WORKING_DIRECTORY "${CMAKE_CURRENT_SOURCE_DIR}"
  USES_TERMINAL
  COMMENT "cargo rustc --release -p dgor-gpu-c")

install(FILES "${_dgor_release_dir}/${DGOR_GPU_SHARED_NAME}"
  DESTINATION "${CMAKE_INSTALL_LIBDIR}"
  PERMISSIONS OWNER_READ OWNER_WRITE OWNER_EXECUTE GROUP_READ GROUP_EXECUTE
    WORLD_READ WORLD_EXECUTE)
install(FILES "${_dgor_release_dir}/${DGOR_GPU_STATIC_NAME}" DESTINATION "${CMAKE_INSTALL_LIBDIR}")
install(FILES "${CMAKE_CURRENT_SOURCE_DIR}/include/dgor_gpu.h"
  DESTINATION "${CMAKE_INSTALL_INCLUDEDIR}")

set(_dgor_config_dir "${CMAKE_INSTALL_LIBDIR}/cmake/dgor_gpu")
configure_package_config_file(
  "${CMAKE_CURRENT_SOURCE_DIR}/cmake/dgor_gpuConfig.cmake.in"
  "${CMAKE_CURRENT_BINARY_DIR}/dgor_gpuConfig.cmake"
  INSTALL_DESTINATION "${_dgor_config_dir}"
  PATH_VARS CMAKE_INSTALL_INCLUDEDIR CMAKE_INSTALL_LIBDIR)
# 0.x: a minor version may break the API, so only the same minor version is compatible.
write_basic_package_version_file(
  "${CMAKE_CURRENT_BINARY_DIR}/dgor_gpuConfigVersion.cmake"
  COMPATIBILITY SameMinorVersion)
install(FILES
  "${CMAKE_CURRENT_BINARY_DIR}/dgor_gpuConfig.cmake"
  "${CMAKE_CURRENT_BINARY_DIR}/dgor_gpuConfigVersion.cmake"
  "${_dgor_native_libs_file}"
  DESTINATION "${_dgor_config_dir}")
