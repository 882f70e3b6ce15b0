# DAQP (issue 16): the C library that .ci/build-daqp builds from its pinned sdist into .build/daqp/.
# Optional until step() uses the backend: when it is found, TIPQP_HAVE_DAQP is ON, the imported
# library tipqp_daqp (libdaqp.a, its headers) exists and the object library tipqp_qp_daqp compiles
# src/qp_daqp.c with the runtime's flags; nothing links them yet. Include after STRICT and SAN.
set(TIPQP_DAQP_DEFAULT_DIR "${CMAKE_CURRENT_LIST_DIR}/../../.build/daqp")
set(TIPQP_DAQP_DIR "${TIPQP_DAQP_DEFAULT_DIR}" CACHE PATH "DAQP built by .ci/build-daqp (include/, lib/libdaqp.a)")
set(TIPQP_HAVE_DAQP OFF)
if(EXISTS "${TIPQP_DAQP_DIR}/lib/libdaqp.a" AND EXISTS "${TIPQP_DAQP_DIR}/include/api.h")
  set(TIPQP_HAVE_DAQP ON)
  add_library(tipqp_daqp STATIC IMPORTED)
  set_target_properties(tipqp_daqp PROPERTIES
    IMPORTED_LOCATION "${TIPQP_DAQP_DIR}/lib/libdaqp.a"
    INTERFACE_SYSTEM_INCLUDE_DIRECTORIES "${TIPQP_DAQP_DIR}/include"
    INTERFACE_INCLUDE_DIRECTORIES "${TIPQP_DAQP_DIR}/include")
  add_library(tipqp_qp_daqp OBJECT "${CMAKE_CURRENT_LIST_DIR}/../src/qp_daqp.c")
  target_include_directories(tipqp_qp_daqp PRIVATE "${CMAKE_CURRENT_LIST_DIR}/../src")
  # SYSTEM: -Werror stays on qp_daqp.c, not on DAQP's headers
  target_include_directories(tipqp_qp_daqp SYSTEM PRIVATE "${TIPQP_DAQP_DIR}/include")
  target_compile_definitions(tipqp_qp_daqp PRIVATE TIPQP_HAVE_DAQP)
  target_compile_options(tipqp_qp_daqp PRIVATE -O2 ${STRICT} ${SAN})
elseif(NOT TIPQP_DAQP_DIR STREQUAL TIPQP_DAQP_DEFAULT_DIR)
  # a folder named on purpose must hold the build
  message(FATAL_ERROR "TIPQP_DAQP_DIR='${TIPQP_DAQP_DIR}' lacks lib/libdaqp.a or include/api.h: run .ci/build-daqp")
endif()
message(STATUS "DAQP backend: ${TIPQP_HAVE_DAQP} (TIPQP_DAQP_DIR=${TIPQP_DAQP_DIR})")
