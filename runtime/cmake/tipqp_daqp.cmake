# DAQP (issue 16): the C library that .ci/build-daqp builds from its pinned sdist into .build/daqp/.
# Required: every QP of the step may run on it (tipqp_backend). Defines the target tipqp_daqp that
# the runtime links: libdaqp.a as built, or, in a sanitizer build, DAQP's own C files compiled with
# the sanitizers (libdaqp.a is built without them, so accesses inside DAQP would go unchecked).
# DAQP's headers come in as SYSTEM includes: -Werror stays on our files. Include after SAN is set.
set(TIPQP_DAQP_DIR "${CMAKE_CURRENT_LIST_DIR}/../../.build/daqp" CACHE PATH "DAQP built by .ci/build-daqp (include/, lib/, src/)")
get_filename_component(TIPQP_DAQP_DIR "${TIPQP_DAQP_DIR}" ABSOLUTE)
# the sources of .ci/build-daqp's SOURCES, listed so that a file left over in src/ is not compiled in
set(TIPQP_DAQP_FILES api avi auxiliary bnb daqp daqp_prox eq_elim factorization hierarchical presolve utils)
set(TIPQP_DAQP_NEED "${TIPQP_DAQP_DIR}/lib/libdaqp.a" "${TIPQP_DAQP_DIR}/include/api.h")
if(TIPQP_SANITIZE)
  foreach(f ${TIPQP_DAQP_FILES})
    list(APPEND TIPQP_DAQP_NEED "${TIPQP_DAQP_DIR}/src/${f}.c")
  endforeach()
endif()
foreach(f ${TIPQP_DAQP_NEED})
  if(NOT EXISTS "${f}")
    message(FATAL_ERROR "TIPQP_DAQP_DIR='${TIPQP_DAQP_DIR}' lacks ${f}: run `bash .ci/build-daqp`")
  endif()
endforeach()
set(TIPQP_DAQP_INCLUDE "${TIPQP_DAQP_DIR}/include")
if(TIPQP_SANITIZE)
  set(TIPQP_DAQP_SOURCES "")
  foreach(f ${TIPQP_DAQP_FILES})
    list(APPEND TIPQP_DAQP_SOURCES "${TIPQP_DAQP_DIR}/src/${f}.c")
  endforeach()
  # DAQP's flags of .ci/build-daqp (C99, -O2, no fast-math) plus the sanitizers; its own warnings
  add_library(tipqp_daqp STATIC ${TIPQP_DAQP_SOURCES})
  target_include_directories(tipqp_daqp SYSTEM PUBLIC "${TIPQP_DAQP_INCLUDE}")
  target_compile_options(tipqp_daqp PRIVATE -O2 ${SAN})
else()
  add_library(tipqp_daqp STATIC IMPORTED)
  set_target_properties(tipqp_daqp PROPERTIES
    IMPORTED_LOCATION "${TIPQP_DAQP_DIR}/lib/libdaqp.a"
    INTERFACE_SYSTEM_INCLUDE_DIRECTORIES "${TIPQP_DAQP_INCLUDE}"
    INTERFACE_INCLUDE_DIRECTORIES "${TIPQP_DAQP_INCLUDE}")
endif()
message(STATUS "DAQP: ${TIPQP_DAQP_DIR} (${TIPQP_SANITIZE}: compiled from its sources with the sanitizers)")
