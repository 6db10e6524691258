# The compiled kernels of wbc (see wbc/kernels.py), built by scikit-build-core at `pip install`.
#
# They compile against the headers and link against the libraries that the `pin` (Pinocchio,
# eigenpy, Boost.Python) and `proxsuite` wheels install under site-packages/cmeel.prefix, and
# `cmeel-eigen`'s Eigen headers: the build needs no system package beyond a C++17 compiler.
cmake_minimum_required(VERSION 3.18)
project(wbc_kernels LANGUAGES CXX)

option(WBC_BUILD_KERNELS "Compile the kernels (OFF: a pure-Python wheel, for packaging tests)" ON)

# robots/ and urdf/ live at the top of the checkout; the wheel carries them inside the package
# (see wbc/resources.py).
install(DIRECTORY robots/ DESTINATION wbc/_data/robots)
install(DIRECTORY urdf/ DESTINATION wbc/_data/urdf)
if(NOT WBC_BUILD_KERNELS)
  return()
endif()

find_package(Python 3.10 REQUIRED COMPONENTS Interpreter Development.Module)

# The cmeel prefixes (site-packages/cmeel.prefix) of the wheels, found without importing them:
# the build environment's Pinocchio (headers and libraries) and the first one with Eigen's
# headers (cmeel-eigen, a build requirement only). In an isolated build, the target
# environment's own cmeel paths come first on sys.path (its cmeel.pth): it may hold another
# pin, or none, and no cmeel-eigen. wbc.kernels checks the versions at import.
set(WBC_FIND_PREFIXES [=[
import pathlib, sys
prefixes = []
for entry in map(pathlib.Path, sys.path):
    prefixes += [entry / "cmeel.prefix", *[p for p in entry.parents if p.name == "cmeel.prefix"]]
# the last one: pip's isolated build environment comes after the target's own cmeel paths
print(next((str(p) for p in reversed(prefixes) if (p / "include" / "pinocchio").is_dir()), ""))
print(next((str(p / "include" / "eigen3") for p in prefixes if (p / "include" / "eigen3" / "Eigen" / "Core").exists()), ""))
]=])
execute_process(
  COMMAND "${Python_EXECUTABLE}" -c "${WBC_FIND_PREFIXES}"
  OUTPUT_VARIABLE found OUTPUT_STRIP_TRAILING_WHITESPACE
  RESULT_VARIABLE found_prefix)
string(REPLACE "\n" ";" found "${found}")
list(GET found 0 CMEEL_PREFIX)
list(LENGTH found n_found)
set(EIGEN_INCLUDE "")
if(n_found GREATER 1)
  list(GET found 1 EIGEN_INCLUDE)
endif()
if(NOT found_prefix EQUAL 0 OR NOT EXISTS "${CMEEL_PREFIX}/include/pinocchio")
  message(FATAL_ERROR "Pinocchio's headers were not found (is the `pin` wheel in the build environment?)")
endif()
if(NOT EIGEN_INCLUDE)
  message(FATAL_ERROR "Eigen's headers were not found (is `cmeel-eigen` in the build environment?)")
endif()
execute_process(
  COMMAND "${Python_EXECUTABLE}" -c "import numpy; print(numpy.get_include())"
  OUTPUT_VARIABLE NUMPY_INCLUDE OUTPUT_STRIP_TRAILING_WHITESPACE)
message(STATUS "wbc kernels: Pinocchio from ${CMEEL_PREFIX}, Eigen from ${EIGEN_INCLUDE}")

set(BOOST_PYTHON "boost_python${Python_VERSION_MAJOR}${Python_VERSION_MINOR}")
foreach(lib pinocchio_default eigenpy ${BOOST_PYTHON})
  find_library(WBC_LIB_${lib} NAMES ${lib} PATHS "${CMEEL_PREFIX}/lib" NO_DEFAULT_PATH REQUIRED)
  list(APPEND WBC_KERNEL_LIBS "${WBC_LIB_${lib}}")
endforeach()

if(NOT CMAKE_BUILD_TYPE)
  set(CMAKE_BUILD_TYPE Release)
endif()

Python_add_library(_wbc_kernels MODULE WITH_SOABI
  wbc/kernels.cpp
  wbc/controllers/momentum_balance_kernel.cpp
  wbc/simulation/contact_step_kernel.cpp)
target_compile_features(_wbc_kernels PRIVATE cxx_std_17)
# The definitions Pinocchio's own CMake target carries (lib/cmake/pinocchio). No -march: Eigen's
# alignment must match the wheels' binaries.
target_compile_definitions(_wbc_kernels PRIVATE
  PINOCCHIO_ENABLE_TEMPLATE_INSTANTIATION
  BOOST_MPL_LIMIT_LIST_SIZE=30
  BOOST_MPL_LIMIT_VECTOR_SIZE=30
  BOOST_MPL_CFG_NO_PREPROCESSED_HEADERS)
target_include_directories(_wbc_kernels SYSTEM PRIVATE
  "${CMEEL_PREFIX}/include" "${EIGEN_INCLUDE}" "${NUMPY_INCLUDE}")
target_link_libraries(_wbc_kernels PRIVATE ${WBC_KERNEL_LIBS})
# Installed at the top of site-packages, beside cmeel.prefix (importing pinocchio first also
# loads these libraries, so the module resolves them either way).
set_target_properties(_wbc_kernels PROPERTIES INSTALL_RPATH "$ORIGIN/cmeel.prefix/lib")

install(TARGETS _wbc_kernels LIBRARY DESTINATION .)
