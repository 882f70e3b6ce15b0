# Builds examples/c_loop against a built runtime (tipqp build):
#   cmake -S examples/c_loop -B build/c_loop -DTIPQP_ROBOT=omms \
#         -DTIPQP_GENERATED_DIR=$PWD/generated/omms -DTIPQP_LIBRARY_DIR=$PWD/.build/runtime-omms
#   cmake --build build/c_loop && build/c_loop/c_loop INPUTS.txt 400
cmake_minimum_required(VERSION 3.16)
project(tipqp_c_loop LANGUAGES C)

set(TIPQP_ROBOT "omms" CACHE STRING "robot whose libtipqp_<robot>.so to link")
set(TIPQP_GENERATED_DIR "" CACHE PATH "generated/<robot> (its robot.h)")
set(TIPQP_LIBRARY_DIR "" CACHE PATH "folder of libtipqp_<robot>.so")
if(NOT EXISTS "${TIPQP_GENERATED_DIR}/robot.h")
  message(FATAL_ERROR "TIPQP_GENERATED_DIR='${TIPQP_GENERATED_DIR}' lacks robot.h")
endif()
find_library(TIPQP_LIB tipqp_${TIPQP_ROBOT} PATHS "${TIPQP_LIBRARY_DIR}" NO_DEFAULT_PATH REQUIRED)

set(CMAKE_C_STANDARD 99)
set(CMAKE_C_STANDARD_REQUIRED ON)
set(CMAKE_C_EXTENSIONS OFF)
add_executable(c_loop main.c)
target_include_directories(c_loop PRIVATE "${CMAKE_CURRENT_SOURCE_DIR}/../../runtime/include" "${TIPQP_GENERATED_DIR}")
target_compile_options(c_loop PRIVATE -O2 -Wall -Wextra -Werror)
target_link_libraries(c_loop PRIVATE "${TIPQP_LIB}" m)
set_target_properties(c_loop PROPERTIES BUILD_RPATH "${TIPQP_LIBRARY_DIR}")
