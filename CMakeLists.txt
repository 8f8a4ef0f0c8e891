# The compiled core `_wbc_core` (docs/compiled_core.md): C++17, nanobind, Eigen and Pinocchio's
# headers, ProxSuite's ProxQP (header-only: no Pinocchio or ProxSuite library is linked, so the
# module has no runtime dependency beyond the Python it was built for). Built by
# scikit-build-core from pyproject.toml; the headers come from the pinned build requirements
# (cmeel-eigen, libpinocchio, cmeel-boost, proxsuite).
cmake_minimum_required(VERSION 3.18)
project(wbc_core LANGUAGES NONE)

option(WBC_BUILD_CORE "Build the compiled core _wbc_core" ON)

# The shipped robots go into the wheel as wbc/_robots (an editable install reads robots/).
if(NOT "${SKBUILD_STATE}" STREQUAL "editable")
  install(DIRECTORY robots/ DESTINATION wbc/_robots PATTERN "__pycache__" EXCLUDE)
endif()

if(NOT WBC_BUILD_CORE)
  return()
endif()

enable_language(CXX)
set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
if(NOT CMAKE_BUILD_TYPE)
  set(CMAKE_BUILD_TYPE Release)
endif()

find_package(Python 3.11 COMPONENTS Interpreter Development.Module REQUIRED)
execute_process(
  COMMAND "${Python_EXECUTABLE}" -m nanobind --cmake_dir
  OUTPUT_STRIP_TRAILING_WHITESPACE OUTPUT_VARIABLE nanobind_ROOT COMMAND_ERROR_IS_FATAL ANY)
find_package(nanobind CONFIG REQUIRED)

# Header folders of the cmeel wheels, found from their installed distributions.
execute_process(
  COMMAND "${Python_EXECUTABLE}" "${CMAKE_CURRENT_SOURCE_DIR}/src/wbc_core/cmeel_include.py"
  OUTPUT_STRIP_TRAILING_WHITESPACE OUTPUT_VARIABLE WBC_CMEEL_INCLUDES COMMAND_ERROR_IS_FATAL ANY)
message(STATUS "wbc_core: header folders ${WBC_CMEEL_INCLUDES}")

# NOMINSIZE: nanobind's default -Os made the kernels ~3x slower than -O2/-O3.
nanobind_add_module(_wbc_core NOMINSIZE NB_STATIC
  src/wbc_core/module.cpp
  src/wbc_core/kinematics.cpp
  src/wbc_core/kkt.cpp
  src/wbc_core/tick.cpp
  src/wbc_core/chains.cpp
  src/wbc_core/qp_proxsuite.cpp)
target_include_directories(_wbc_core SYSTEM PRIVATE ${WBC_CMEEL_INCLUDES})
# Pinocchio header-only: the compile definitions of its default target, without
# PINOCCHIO_ENABLE_TEMPLATE_INSTANTIATION (which would need libpinocchio_default.so).
target_compile_definitions(_wbc_core PRIVATE
  BOOST_MPL_LIMIT_LIST_SIZE=30 BOOST_MPL_LIMIT_VECTOR_SIZE=30
  BOOST_MPL_CFG_NO_PREPROCESSED_HEADERS BOOST_FUSION_INVOKE_MAX_ARITY=12
  EIGEN_MPL2_ONLY)
install(TARGETS _wbc_core LIBRARY DESTINATION .)
