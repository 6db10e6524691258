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

set(WBC_KERNEL_SOURCES
  wbc/kernels.cpp
  wbc/controllers/momentum_balance_kernel.cpp
  wbc/simulation/contact_step_kernel.cpp)

# Reuse a module built from the same sources against the same libraries. pip builds in a new
# isolated environment each time, so the include paths (and with them every compile command)
# change between two `pip install .` of the same checkout, and CMake alone would rebuild
# everything; the build directory (build/{wheel_tag}, pyproject.toml) keeps the module of each
# key instead. The key hashes everything the compiled code depends on: this file, the C++
# sources and headers of wbc, the version headers of Pinocchio, eigenpy, proxsuite, Eigen,
# Boost and numpy, the compiler, its flags and Python's ABI. Set WBC_REBUILD_KERNELS=1 (or
# delete build/) to compile anyway.
file(GLOB_RECURSE WBC_KERNEL_HEADERS "${CMAKE_SOURCE_DIR}/wbc/*.hpp")
set(key_files "${CMAKE_SOURCE_DIR}/CMakeLists.txt" ${WBC_KERNEL_HEADERS})
foreach(src ${WBC_KERNEL_SOURCES})
  list(APPEND key_files "${CMAKE_SOURCE_DIR}/${src}")
endforeach()
foreach(header pinocchio/config.hpp eigenpy/config.hpp proxsuite/config.hpp boost/version.hpp)
  list(APPEND key_files "${CMEEL_PREFIX}/include/${header}")
endforeach()
list(APPEND key_files "${EIGEN_INCLUDE}/Eigen/src/Core/util/Macros.h"
  "${NUMPY_INCLUDE}/numpy/_numpyconfig.h")
set(key_text "${CMAKE_CXX_COMPILER_ID} ${CMAKE_CXX_COMPILER_VERSION} ${CMAKE_CXX_FLAGS} \
${CMAKE_BUILD_TYPE} ${Python_SOABI}")
foreach(f ${key_files})
  if(EXISTS "${f}")
    file(SHA256 "${f}" h)
  else()
    set(h "missing")
  endif()
  string(APPEND key_text " ${h}")
endforeach()
string(SHA256 WBC_KERNEL_KEY "${key_text}")
string(SUBSTRING "${WBC_KERNEL_KEY}" 0 16 WBC_KERNEL_KEY)
set(WBC_KERNEL_CACHE "${CMAKE_BINARY_DIR}/kernel-cache/${WBC_KERNEL_KEY}")
set(WBC_KERNEL_FILE "_wbc_kernels.${Python_SOABI}${CMAKE_SHARED_MODULE_SUFFIX}")
if(EXISTS "${WBC_KERNEL_CACHE}/${WBC_KERNEL_FILE}" AND NOT "$ENV{WBC_REBUILD_KERNELS}" STREQUAL "1")
  message(STATUS "wbc kernels: reusing ${WBC_KERNEL_CACHE}/${WBC_KERNEL_FILE} (same sources and libraries)")
  install(FILES "${WBC_KERNEL_CACHE}/${WBC_KERNEL_FILE}" DESTINATION .)
  install(FILES stubs/_wbc_kernels.pyi DESTINATION .)
  return()
endif()
message(STATUS "wbc kernels: compiling (key ${WBC_KERNEL_KEY})")

Python_add_library(_wbc_kernels MODULE WITH_SOABI ${WBC_KERNEL_SOURCES})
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
# loads these libraries, so the module resolves them either way). Built with that RPATH, so
# that the copy kept in the cache is the installed file.
set_target_properties(_wbc_kernels PROPERTIES
  INSTALL_RPATH "$ORIGIN/cmeel.prefix/lib" BUILD_WITH_INSTALL_RPATH ON)
add_custom_command(TARGET _wbc_kernels POST_BUILD
  COMMAND "${CMAKE_COMMAND}" -E make_directory "${WBC_KERNEL_CACHE}"
  COMMAND "${CMAKE_COMMAND}" -E copy "$<TARGET_FILE:_wbc_kernels>" "${WBC_KERNEL_CACHE}/${WBC_KERNEL_FILE}")

install(TARGETS _wbc_kernels LIBRARY DESTINATION .)
# Its type stubs, beside it (PEP 561: a stub file next to the module).
install(FILES stubs/_wbc_kernels.pyi DESTINATION .)
