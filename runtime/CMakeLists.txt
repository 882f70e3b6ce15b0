# libtipqp_<robot>.so = this runtime + the robot's generated CasADi C + its OSQP embedded code + DAQP.
#   cmake -S runtime -B BUILD -DTIPQP_GENERATED_DIR=/abs/generated/omms -DTIPQP_ROBOT=omms
cmake_minimum_required(VERSION 3.18)
project(tipqp_runtime LANGUAGES C)

set(TIPQP_GENERATED_DIR "" CACHE PATH "generated/<robot> folder written by tipqp generate")
set(TIPQP_ROBOT "" CACHE STRING "robot name (the TIPQP_API prefix is tipqp_<robot>_)")
option(TIPQP_SANITIZE "build with AddressSanitizer + UndefinedBehaviorSanitizer" OFF)

if(NOT TIPQP_ROBOT MATCHES "^[A-Za-z][A-Za-z0-9_]*$")
  message(FATAL_ERROR "TIPQP_ROBOT must be a C identifier, got '${TIPQP_ROBOT}'")
endif()
set(GEN "${TIPQP_GENERATED_DIR}")
foreach(f robot.h functions.h functions.c osqp/osqp_configure.h osqp/tipqp_osqp_config.h)
  if(NOT EXISTS "${GEN}/${f}")
    message(FATAL_ERROR "TIPQP_GENERATED_DIR='${GEN}' lacks ${f}: run `tipqp generate` first")
  endif()
endforeach()

include("${CMAKE_CURRENT_SOURCE_DIR}/cmake/tipqp_version.cmake")

set(CMAKE_C_STANDARD 99)
set(CMAKE_C_STANDARD_REQUIRED ON)
set(CMAKE_C_EXTENSIONS OFF)
set(CMAKE_POSITION_INDEPENDENT_CODE ON)
set(CMAKE_LIBRARY_OUTPUT_DIRECTORY "${CMAKE_BINARY_DIR}")

# The sources are listed by the caller (tipqp build reads them from the manifest), never
# globbed: a file dropped into the generated folder must not be compiled into the library.
set(TIPQP_CASADI_SOURCES "" CACHE STRING "generated CasADi C files (;-list of absolute paths)")
# OSQP's own sources are not in the generated folder (the same for every robot): tipqp build stages
# them from the pinned osqp package, checked against the manifest's sha256 (codegen/tipqp/osqp_sources.py)
set(TIPQP_OSQP_SOURCES "" CACHE STRING "OSQP's C files and the folder's workspace (;-list of absolute paths)")
set(TIPQP_OSQP_INCLUDE_DIRS "" CACHE STRING "the folder's osqp/ and the staged OSQP inc/public, inc/private (;-list)")
if(NOT TIPQP_CASADI_SOURCES OR NOT TIPQP_OSQP_SOURCES OR NOT TIPQP_OSQP_INCLUDE_DIRS)
  message(FATAL_ERROR "pass -DTIPQP_CASADI_SOURCES=, -DTIPQP_OSQP_SOURCES= and -DTIPQP_OSQP_INCLUDE_DIRS= (tipqp build does)")
endif()
set(CASADI_SOURCES ${TIPQP_CASADI_SOURCES})
set(OSQP_SOURCES ${TIPQP_OSQP_SOURCES})
set(RUNTIME_SOURCES
  src/memory.c src/step.c src/run.c src/osqp_glue.c src/casadi_sparsity.c src/geometry.c
  src/fallback.c src/status.c src/task_scale.c src/qp_backend.c src/qp_eliminate.c src/daqp_glue.c src/qp_daqp.c)

set(STRICT -Wall -Wextra -Werror)
set(OSQP_INCLUDES ${TIPQP_OSQP_INCLUDE_DIRS})
if(TIPQP_SANITIZE)
  set(SAN -fsanitize=address,undefined -fno-omit-frame-pointer -fno-sanitize-recover=undefined)
endif()
include("${CMAKE_CURRENT_SOURCE_DIR}/cmake/tipqp_daqp.cmake")  # target tipqp_daqp

# OSQP's own sources: -O2 but default warnings only (they are OSQP's, not ours to fix)
add_library(tipqp_osqp OBJECT ${OSQP_SOURCES})
target_include_directories(tipqp_osqp PRIVATE ${OSQP_INCLUDES})
target_compile_options(tipqp_osqp PRIVATE -O2 ${SAN})

add_library(tipqp_casadi OBJECT ${CASADI_SOURCES})
target_include_directories(tipqp_casadi PRIVATE "${GEN}")
target_compile_options(tipqp_casadi PRIVATE -O2 ${STRICT} ${SAN})

set(LIB tipqp_${TIPQP_ROBOT})
add_library(${LIB} SHARED ${RUNTIME_SOURCES} $<TARGET_OBJECTS:tipqp_osqp> $<TARGET_OBJECTS:tipqp_casadi>)
target_include_directories(${LIB} PRIVATE include src "${GEN}")
target_include_directories(${LIB} SYSTEM PRIVATE ${OSQP_INCLUDES})  # -Werror stays on our code
target_compile_options(${LIB} PRIVATE -O2 ${STRICT} ${SAN})
target_compile_definitions(${LIB} PRIVATE "TIPQP_VERSION=\"${TIPQP_VERSION_VALUE}\"")
# libdaqp.a's objects land in the library; the version script below keeps their symbols local
target_link_libraries(${LIB} PRIVATE tipqp_daqp m)

# export exactly the public API of include/tipqp/planner.h and tools.h (run, log_cols, and the generated
# fk with its work sizes, so that a tool anchors a task without the symbolic model); OSQP's osqp_* and
# CasADi's other symbols stay local so they cannot interpose with another OSQP in the same process
# (e.g. Python's osqp); DAQP's daqp_* and the backend's tipqp_daqp_* likewise (Python's daqp)
set(EXPORTS memory_size init release step dims status_str version abi run log_cols fk fk_work set_backend backend)
set(MAP "{\n  global:\n")
foreach(s ${EXPORTS})
  string(APPEND MAP "    tipqp_${TIPQP_ROBOT}_${s};\n")
endforeach()
string(APPEND MAP "  local: *;\n};\n")
# CONFIGURE writes only a changed content: the library LINK_DEPENDS on the map, and a rewrite on
# every configure relinked the library and its drivers on every `tipqp build`/`run`
file(CONFIGURE OUTPUT "${CMAKE_BINARY_DIR}/exports.map" CONTENT "${MAP}" @ONLY)
target_link_options(${LIB} PRIVATE "-Wl,--version-script=${CMAKE_BINARY_DIR}/exports.map" -Wl,--no-undefined ${SAN})
set_target_properties(${LIB} PROPERTIES LINK_DEPENDS "${CMAKE_BINARY_DIR}/exports.map")

# Harnesses (issue 6): a scenario driver for sanitizer/valgrind/soak runs without Python, and a
# seeded fuzz driver of step(). They link the library above and use its public API.
foreach(tool tools/scenario_driver fuzz/fuzz_step)
  get_filename_component(name ${tool} NAME)
  add_executable(tipqp_${name} ${tool}.c)
  target_include_directories(tipqp_${name} PRIVATE include src "${GEN}")
  target_compile_options(tipqp_${name} PRIVATE -O2 ${STRICT} ${SAN})
  target_link_options(tipqp_${name} PRIVATE ${SAN})
  target_link_libraries(tipqp_${name} PRIVATE ${LIB} m)
  set_target_properties(tipqp_${name} PROPERTIES BUILD_RPATH "${CMAKE_BINARY_DIR}")
endforeach()
# the driver's --se2 check runs the private integrator of run(), which the library does not export
target_sources(tipqp_scenario_driver PRIVATE src/geometry.c)
# the same driver counting the heap calls of run() (tools/heap_count.c replaces malloc for the
# process, which the sanitizers do themselves: normal builds only)
if(NOT TIPQP_SANITIZE)
  add_executable(tipqp_scenario_driver_counted tools/scenario_driver.c tools/heap_count.c src/geometry.c)
  target_include_directories(tipqp_scenario_driver_counted PRIVATE include src tools "${GEN}")
  target_compile_definitions(tipqp_scenario_driver_counted PRIVATE TIPQP_COUNT_HEAP)
  target_compile_options(tipqp_scenario_driver_counted PRIVATE -O2 ${STRICT})
  target_link_libraries(tipqp_scenario_driver_counted PRIVATE ${LIB} m)
  set_target_properties(tipqp_scenario_driver_counted PROPERTIES BUILD_RPATH "${CMAKE_BINARY_DIR}")
endif()
