# tipqp_bench: the runtime's sources + a robot's generated code, linked statically into one
# executable (so the bench can call the generated functions and OSQP directly, and so its
# malloc interposition sees every allocation). Compiled with the runtime's flags (-O2).
#   cmake -S runtime/bench -B BUILD -DTIPQP_GENERATED_DIR=/abs/generated/omms -DCMAKE_BUILD_TYPE=Release
cmake_minimum_required(VERSION 3.16)
project(tipqp_bench LANGUAGES C)

set(TIPQP_GENERATED_DIR "" CACHE PATH "generated/<robot> folder written by tipqp generate")
# the growth study compiles the (large) CasADi file once with the runtime's flags to time it,
# and links that object here instead of compiling it a second time
set(TIPQP_BENCH_CASADI_OBJECT "" CACHE FILEPATH "prebuilt object of tipqp_<robot>_casadi.c (optional)")
set(GEN "${TIPQP_GENERATED_DIR}")
if(NOT EXISTS "${GEN}/robot.h")
  message(FATAL_ERROR "TIPQP_GENERATED_DIR='${GEN}' lacks robot.h: run `tipqp generate` first")
endif()
set(RT "${CMAKE_CURRENT_SOURCE_DIR}/..")

set(CMAKE_C_STANDARD 99)
set(CMAKE_C_STANDARD_REQUIRED ON)
set(CMAKE_C_EXTENSIONS OFF)

# generated sources listed by the caller from the manifest (tipqp.build.generated_sources), never globbed
set(TIPQP_CASADI_SOURCES "" CACHE STRING "generated CasADi C files (;-list of absolute paths)")
# OSQP's own sources are not in the generated folder (the same for every robot): tipqp build stages
# them from the pinned osqp package, checked against the manifest's sha256 (codegen/tipqp/osqp_sources.py)
set(TIPQP_OSQP_SOURCES "" CACHE STRING "OSQP's C files and the folder's workspace (;-list of absolute paths)")
set(TIPQP_OSQP_INCLUDE_DIRS "" CACHE STRING "the folder's osqp/ and the staged OSQP inc/public, inc/private (;-list)")
if(NOT TIPQP_CASADI_SOURCES OR NOT TIPQP_OSQP_SOURCES OR NOT TIPQP_OSQP_INCLUDE_DIRS)
  message(FATAL_ERROR "pass -DTIPQP_CASADI_SOURCES=, -DTIPQP_OSQP_SOURCES= and -DTIPQP_OSQP_INCLUDE_DIRS= (tipqp bench does)")
endif()
set(CASADI_SOURCES ${TIPQP_CASADI_SOURCES})
if(TIPQP_BENCH_CASADI_OBJECT)
  list(FILTER CASADI_SOURCES EXCLUDE REGEX "_casadi\\.c$")
endif()
set(OSQP_SOURCES ${TIPQP_OSQP_SOURCES})
file(GLOB RUNTIME_SOURCES CONFIGURE_DEPENDS "${RT}/src/*.c")
set(STRICT -Wall -Wextra -Werror)
set(OSQP_INCLUDES ${TIPQP_OSQP_INCLUDE_DIRS})
# DAQP (the second QP backend), as the runtime's own build links it: the target tipqp_daqp
include("${RT}/cmake/tipqp_daqp.cmake")

add_library(bench_osqp OBJECT ${OSQP_SOURCES})
target_include_directories(bench_osqp PRIVATE ${OSQP_INCLUDES})
target_compile_options(bench_osqp PRIVATE -O2)

add_library(bench_casadi OBJECT ${CASADI_SOURCES})
target_include_directories(bench_casadi PRIVATE "${GEN}")
target_compile_options(bench_casadi PRIVATE -O2 ${STRICT})

include("${RT}/cmake/tipqp_version.cmake")
# tipqp_bench (bench.c: the step and its parts) and tipqp_bench_run (run_bench.c: whole scenarios
# through run(), per backend) link the same objects with the same flags
function(tipqp_bench_program name main)
  add_executable(${name} ${main} alloc_count.c bench_io.c ${RUNTIME_SOURCES}
                 $<TARGET_OBJECTS:bench_osqp> $<TARGET_OBJECTS:bench_casadi> ${TIPQP_BENCH_CASADI_OBJECT})
  target_include_directories(${name} PRIVATE "${RT}/include" "${RT}/src" "${GEN}")
  target_include_directories(${name} SYSTEM PRIVATE ${OSQP_INCLUDES})
  target_compile_options(${name} PRIVATE -O2 -g ${STRICT})
  target_link_libraries(${name} PRIVATE tipqp_daqp m)
  target_compile_definitions(${name} PRIVATE "TIPQP_VERSION=\"${TIPQP_VERSION_VALUE}\"")
  # symbols bound at load, not at their first call: the dynamic linker's lazy binding would add its
  # own instructions to the first step() that calls a libm function, so counts would differ by pass
  target_link_options(${name} PRIVATE -Wl,-z,now)
endfunction()
tipqp_bench_program(tipqp_bench bench.c)
tipqp_bench_program(tipqp_bench_run run_bench.c)
# tipqp_bench_noise (noise_probe.c): a fixed loop of a step's length, the machine's own timing tail
add_executable(tipqp_bench_noise noise_probe.c)
target_compile_options(tipqp_bench_noise PRIVATE -O2 ${STRICT})
