# tipqp_pin_bench: Pinocchio's double-precision algorithms on a URDF, timed (tipqp bench).
# Built against the pin wheel exactly like codegen/exporter/ (tipqp.bench.pinocchio_bench
# passes the wheel's cmeel prefix); -O2 like the generated C it is compared with.
cmake_minimum_required(VERSION 3.16)
project(tipqp_pin_bench LANGUAGES CXX)
if(NOT CMAKE_BUILD_TYPE)
  set(CMAKE_BUILD_TYPE Release)
endif()
set(CMAKE_CXX_FLAGS_RELEASE "-O2 -DNDEBUG")
set(Boost_NO_WARN_NEW_VERSIONS ON)
find_package(pinocchio CONFIG REQUIRED)
add_executable(tipqp_pin_bench pin_bench.cpp)
target_compile_features(tipqp_pin_bench PRIVATE cxx_std_17)
target_link_libraries(tipqp_pin_bench PRIVATE pinocchio::pinocchio_parsers)
