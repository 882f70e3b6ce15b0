# Builds tipqp_exporter against the pip wheels only (pin + casadi): no system
# Pinocchio/CasADi/Eigen/Boost is needed or looked at first.
#
#   cmake -S codegen/exporter -B BUILD \
#     -DCMAKE_PREFIX_PATH=<site-packages>/cmeel.prefix \
#     -Dcasadi_DIR=<site-packages>/casadi/cmake
#
# tipqp.symbolic.exporter passes exactly these (it asks the running Python
# where the wheels live).
cmake_minimum_required(VERSION 3.16)
project(tipqp_exporter LANGUAGES CXX)

# Compiling the casadi::SX instantiations takes ~1.5-2 min and ~4 GiB at -O0 or
# -O1 alike (measured; -O1 was not slower), so use -O1; higher levels only add
# compile time, and the exporter runs in well under a second either way.
if(NOT CMAKE_BUILD_TYPE)
  set(CMAKE_BUILD_TYPE Release)
endif()
set(CMAKE_CXX_FLAGS_RELEASE "-O1")

# The cmeel Boost is newer than this CMake's FindBoost knows about; harmless.
set(Boost_NO_WARN_NEW_VERSIONS ON)

# Imported targets carry Pinocchio's required definitions
# (BOOST_MPL_LIMIT_LIST_SIZE=30, PINOCCHIO_WITH_URDFDOM, ...), include dirs
# and the transitive libraries, so nothing is copied by hand here.
find_package(pinocchio CONFIG REQUIRED)
find_package(casadi CONFIG REQUIRED)

add_executable(tipqp_exporter export_rigid_body.cpp)
target_compile_features(tipqp_exporter PRIVATE cxx_std_17)
# pinocchio_parsers provides the compiled URDF tree walker; the rest of
# Pinocchio is header-only for casadi::SX.
target_link_libraries(tipqp_exporter PRIVATE pinocchio::pinocchio_parsers casadi::casadi)
