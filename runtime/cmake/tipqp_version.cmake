# TIPQP_VERSION_VALUE: the package version that version() reports, read from pyproject.toml (its
# one written place) unless -DTIPQP_VERSION=... is given (a runtime copied without the package).
set(TIPQP_VERSION "" CACHE STRING "tipqp version (default: pyproject.toml beside runtime/)")
if(TIPQP_VERSION)
  set(TIPQP_VERSION_VALUE "${TIPQP_VERSION}")
else()
  file(STRINGS "${CMAKE_CURRENT_LIST_DIR}/../../pyproject.toml" _tipqp_ver REGEX "^version *= *\"[^\"]+\"" LIMIT_COUNT 1)
  string(REGEX REPLACE "^version *= *\"([^\"]+)\".*" "\\1" TIPQP_VERSION_VALUE "${_tipqp_ver}")
  if(NOT TIPQP_VERSION_VALUE)
    message(FATAL_ERROR "no version = \"...\" line in pyproject.toml: pass -DTIPQP_VERSION=...")
  endif()
endif()
