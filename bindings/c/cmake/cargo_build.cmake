# Builds libdgor_gpu_c.so/.a with cargo and writes NATIVE_LIBS_FILE, which sets
# _dgor_gpu_native_static_libs to the system libraries the static library needs.
#
#   cmake -DCARGO=… -DMANIFEST=…/bindings/c/Cargo.toml -DTARGET_DIR=… -DNATIVE_LIBS_FILE=… -P cargo_build.cmake
#
# rustc prints those libraries ("note: native-static-libs: -lgcc_s -lutil …") only when asked
# (`--print native-static-libs`); cargo replays the note when the crate is up to date.
foreach(var CARGO MANIFEST TARGET_DIR NATIVE_LIBS_FILE)
  if(NOT DEFINED ${var})
    message(FATAL_ERROR "cargo_build.cmake: -D${var}=… is required")
  endif()
endforeach()

function(dgor_cargo_rustc out_log)
  execute_process(
    COMMAND "${CARGO}" rustc --release --lib --manifest-path "${MANIFEST}"
      --target-dir "${TARGET_DIR}" -- --print native-static-libs
    RESULT_VARIABLE status
    ERROR_VARIABLE log
    ECHO_ERROR_VARIABLE)
  if(NOT status EQUAL 0)
    message(FATAL_ERROR "cargo rustc --release -p dgor-gpu-c failed (${status})")
  endif()
  set(${out_log} "${log}" PARENT_SCOPE)
endfunction()

dgor_cargo_rustc(log)
if(NOT log MATCHES "native-static-libs: ([^\r\n]*)")
  # An up-to-date crate whose note was not kept: rebuild this one crate to see it again.
  execute_process(COMMAND "${CARGO}" clean --release -p dgor-gpu-c --manifest-path "${MANIFEST}"
    --target-dir "${TARGET_DIR}")
  dgor_cargo_rustc(log)
  if(NOT log MATCHES "native-static-libs: ([^\r\n]*)")
    message(FATAL_ERROR "rustc did not report the static library's native-static-libs")
  endif()
endif()

separate_arguments(flags UNIX_COMMAND "${CMAKE_MATCH_1}")
set(libs "")
foreach(flag IN LISTS flags)
  if(flag MATCHES "^-l(.+)$")
    list(APPEND libs "${CMAKE_MATCH_1}")
  else()
    list(APPEND libs "${flag}")
  endif()
endforeach()
set(text "# Written by bindings/c/cmake/cargo_build.cmake from rustc's --print native-static-libs.\n")
string(APPEND text "set(_dgor_gpu_native_static_libs \"${libs}\")\n")
file(WRITE "${NATIVE_LIBS_FILE}" "${text}")
message(STATUS "libdgor_gpu_c.a needs: ${libs}")
