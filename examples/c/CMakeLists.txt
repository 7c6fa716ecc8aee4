# The C example against an installed dgor-gpu C package:
#
#   cmake -S examples/c -B build-example -DCMAKE_PREFIX_PATH=PREFIX && cmake --build build-example
#
# builds `refine` (C, linked to the shared library) and, when a C++ compiler exists,
# `refine_cxx` (the same source compiled as C++, linked to the static library).
cmake_minimum_required(VERSION 3.18)
project(dgor_gpu_example LANGUAGES C)

find_package(dgor_gpu 0.1 REQUIRED)

add_executable(refine refine.c)
target_link_libraries(refine PRIVATE dgor_gpu::dgor_gpu)

include(CheckLanguage)
check_language(CXX)
if(CMAKE_CXX_COMPILER)
  enable_language(CXX)
  add_executable(refine_cxx refine_cxx.cpp)
  target_include_directories(refine_cxx PRIVATE "${CMAKE_CURRENT_SOURCE_DIR}")
  target_link_libraries(refine_cxx PRIVATE dgor_gpu::dgor_gpu_static)
else()
  message(STATUS "no C++ compiler: refine_cxx is not built")
endif()

if(CMAKE_C_COMPILER_ID MATCHES "GNU|Clang")
  target_compile_options(refine PRIVATE -std=c99 -Wall -Wextra -Werror -pedantic)
  if(TARGET refine_cxx)
    target_compile_options(refine_cxx PRIVATE -Wall -Wextra -Werror)
  endif()
endif()
