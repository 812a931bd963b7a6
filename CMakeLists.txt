# The native kernel (mmpc/native/kernel.cpp) as built by the package's build backend (scikit-build-core):
# `pip install .`, `pip install -e .` and `make` run this file. The kernel is a plain C ABI shared library that
# mmpc/native/__init__.py loads with ctypes; it links the libpinocchio_default of the `pin` wheel found in the
# build environment (pyproject's [build-system] requires), through the imported target of that wheel's
# pinocchioConfig.cmake (its compile definitions, PINOCCHIO_ENABLE_TEMPLATE_INSTANTIATION among them, come with
# the target). The same library can be built at run time by `python -m mmpc.native.build` (other pin versions,
# a tree without an install).
cmake_minimum_required(VERSION 3.18)
project(mmpc_native LANGUAGES CXX)

# Flags that matter for the results, as in mmpc/native/build.py: -O3, no fused multiply-add (the
# x86-64 wheel's library is built for the baseline ISA, which has none), C++17.
set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
if(NOT CMAKE_BUILD_TYPE)
  set(CMAKE_BUILD_TYPE Release)
endif()
set(CMAKE_CXX_FLAGS_RELEASE "-O3 -DNDEBUG")

# The pin wheel's cmeel prefix (headers, libpinocchio_default, pinocchioConfig.cmake) in the build environment.
find_package(Python COMPONENTS Interpreter REQUIRED)
execute_process(
  COMMAND "${Python_EXECUTABLE}" -m cmeel cmake
  OUTPUT_VARIABLE MMPC_CMEEL_PREFIX
  OUTPUT_STRIP_TRAILING_WHITESPACE
  RESULT_VARIABLE _cmeel_rc)
if(NOT _cmeel_rc EQUAL 0 OR NOT IS_DIRECTORY "${MMPC_CMEEL_PREFIX}")
  message(FATAL_ERROR "mmpc: `python -m cmeel cmake` failed: the build environment needs the pin wheel")
endif()
list(PREPEND CMAKE_PREFIX_PATH "${MMPC_CMEEL_PREFIX}")
# pinocchioConfig.cmake finds all of Pinocchio's dependencies, urdfdom_headers among them, which the pin wheel's
# cmeel-urdfdom does not ship (neither headers nor config). The kernel links only pinocchio_default, not the URDF
# parser: an empty stand-in config lets find_package(pinocchio) through when the real one is absent.
find_package(urdfdom_headers CONFIG QUIET)
if(NOT urdfdom_headers_FOUND)
  set(_stub "${CMAKE_CURRENT_BINARY_DIR}/stub/urdfdom_headers")
  file(WRITE "${_stub}/urdfdom_headersConfig.cmake"
    "# mmpc: stand-in (the pin wheel ships no urdfdom_headers; the kernel does not use the URDF parser)\n"
    "set(urdfdom_headers_INCLUDE_DIRS \"\")\nset(urdfdom_headers_LIBRARIES \"\")\n")
  set(urdfdom_headers_DIR "${_stub}" CACHE PATH "" FORCE)
endif()
find_package(pinocchio CONFIG REQUIRED)
message(STATUS "mmpc: Pinocchio ${pinocchio_VERSION} from ${MMPC_CMEEL_PREFIX}")

# shared_pass.hpp restates Pinocchio 4.1's rnea/aba steps (src/algorithm/rnea.hxx, aba.hxx) statement for
# statement: it is compiled only against the versions it was verified on. For any other version the wheel
# carries no kernel, only the reason (kernel-skipped.txt, which the loader logs), and mmpc runs its Python
# loops (or `python -m mmpc.native.build` at run time, which refuses the same versions).
set(MMPC_VERIFIED_MIN 4.1)
set(MMPC_VERIFIED_BELOW 4.2)
set(_dest mmpc/native)
if(pinocchio_VERSION VERSION_LESS MMPC_VERIFIED_MIN OR NOT pinocchio_VERSION VERSION_LESS MMPC_VERIFIED_BELOW)
  set(_why "built against Pinocchio ${pinocchio_VERSION}; shared_pass.hpp is verified on ${MMPC_VERIFIED_MIN}.x only")
  message(WARNING "mmpc: the native kernel is not built: ${_why}")
  file(WRITE "${CMAKE_CURRENT_BINARY_DIR}/kernel-skipped.txt" "${_why}\n")
  install(FILES "${CMAKE_CURRENT_BINARY_DIR}/kernel-skipped.txt" DESTINATION ${_dest})
  return()
endif()

add_library(mmpc_kernel SHARED mmpc/native/kernel.cpp)
# The sources the library is built from, hashed as mmpc/native/build.py source_hash() does: the loader uses the
# library only when it matches the sources next to it (an editable install whose kernel.cpp was edited since).
set(_hashes "")
foreach(_f kernel.cpp robot.hpp shared_pass.hpp base_step.hpp batch.hpp plant_step.hpp base_track.hpp base_batch.hpp cmpc_step.hpp cmpc_qp.hpp daqp_route.hpp)
  file(SHA256 "${CMAKE_CURRENT_SOURCE_DIR}/mmpc/native/${_f}" _h)
  string(APPEND _hashes "${_h}\n")
endforeach()
string(SHA256 MMPC_SOURCE_HASH "${_hashes}")
string(SUBSTRING "${MMPC_SOURCE_HASH}" 0 16 MMPC_SOURCE_HASH)
target_compile_definitions(mmpc_kernel PRIVATE MMPC_SOURCE_HASH="${MMPC_SOURCE_HASH}")
set_property(DIRECTORY APPEND PROPERTY CMAKE_CONFIGURE_DEPENDS
  mmpc/native/kernel.cpp mmpc/native/robot.hpp mmpc/native/shared_pass.hpp mmpc/native/base_step.hpp
  mmpc/native/batch.hpp mmpc/native/plant_step.hpp mmpc/native/base_track.hpp mmpc/native/base_batch.hpp
  mmpc/native/cmpc_step.hpp mmpc/native/cmpc_qp.hpp mmpc/native/daqp_route.hpp)
target_link_libraries(mmpc_kernel PRIVATE pinocchio::pinocchio_default)
target_compile_options(mmpc_kernel PRIVATE -ffp-contract=off)
if(CMAKE_SYSTEM_NAME STREQUAL "Linux")
  target_link_options(mmpc_kernel PRIVATE -Wl,--no-undefined) # a missing symbol fails here, not at load time
endif()
# Installed as site-packages/mmpc/native/libmmpc_kernel.so next to site-packages/cmeel.prefix/lib (the pin
# wheel's libraries). The loader imports pinocchio first, so libpinocchio_default is already mapped by soname
# when the kernel is loaded; the rpath covers a kernel loaded on its own.
set_target_properties(mmpc_kernel PROPERTIES
  OUTPUT_NAME mmpc_kernel
  BUILD_WITH_INSTALL_RPATH ON
  INSTALL_RPATH "$ORIGIN/../../cmeel.prefix/lib")
install(TARGETS mmpc_kernel LIBRARY DESTINATION ${_dest})
