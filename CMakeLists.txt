cmake_minimum_required(VERSION 3.25)
project(LightLocVK VERSION 0.1.0 LANGUAGES CXX)

# LightLoc-VK: LiDAR localization (LightLoc, CVPR 2025) on Vulkan compute shaders.
# Layers, each depending only on those before it: runtime/ -> ops/ -> lightloc/ -> tools/.
# Each layer is its own static library (lightloc_runtime, lightloc_ops, lightloc_data, ...), so
# that the layering is enforced by the linker; applications link the single umbrella target
# `lightloc` (or `LightLoc::lightloc`). tests/ mirrors the tree, one GoogleTest executable per folder.

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_POSITION_INDEPENDENT_CODE ON)
# compile_commands.json for clang-tidy (`make lint`).
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()
# -Wno-missing-field-initializers: the Vulkan idiom `VkFooInfo info{VK_STRUCTURE_TYPE_FOO_INFO};`
# value-initializes the remaining members on purpose.
add_compile_options(-Wall -Wextra -Wno-missing-field-initializers)
# Warnings are errors in CI builds (docs/testing.md, "Build checks"): ON by default when the
# environment variable CI is set (CI services and .ci/run set it; the Makefile passes it on every
# configure). Only the project's own code is affected: every third-party header comes from an
# imported target, whose include directories are system (-isystem) directories without warnings.
if(DEFINED ENV{CI})
  set(lightloc_werror_default ON)
else()
  set(lightloc_werror_default OFF)
endif()
option(LIGHTLOC_WERROR "Treat compiler warnings as errors (default: ON when \$CI is set)" ${lightloc_werror_default})
if(LIGHTLOC_WERROR)
  add_compile_options(-Werror)
endif()

# Sanitizer build (`make test SANITIZE=address,undefined`, docs/testing.md, "Sanitizers"): every
# project target compiled and linked with -fsanitize=<list>; a UBSan report aborts the test (a
# failure ctest sees) instead of printing and going on. Use its own build folder.
set(LIGHTLOC_SANITIZE "" CACHE STRING "Sanitizers for every target, e.g. address,undefined (empty: none)")
if(LIGHTLOC_SANITIZE)
  if(LIGHTLOC_FUZZ)
    message(FATAL_ERROR "LIGHTLOC_FUZZ already builds with ASan and UBSan: leave LIGHTLOC_SANITIZE empty")
  endif()
  add_compile_options(-fsanitize=${LIGHTLOC_SANITIZE} -fno-omit-frame-pointer)
  if(LIGHTLOC_SANITIZE MATCHES "undefined")
    add_compile_options(-fno-sanitize-recover=undefined)
  endif()
  add_link_options(-fsanitize=${LIGHTLOC_SANITIZE})
endif()

# Build time (docs/building.md): a unity build compiles each target's sources in batches, so the
# heavy headers (Eigen, nlohmann/json, GoogleTest, CLI11) are parsed once per batch, not per file.
# OFF gives quicker rebuilds after editing one file; the code compiles either way (CI builds ON).
option(LIGHTLOC_UNITY_BUILD "Compile each target's sources in batches (unity build)" ON)
set(LIGHTLOC_UNITY_BATCH 8 CACHE STRING "Sources per unity batch")
if(LIGHTLOC_UNITY_BUILD)
  set(CMAKE_UNITY_BUILD ON)
  set(CMAKE_UNITY_BUILD_BATCH_SIZE ${LIGHTLOC_UNITY_BATCH})
endif()

option(LIGHTLOC_BUILD_TESTS "Build the GoogleTest suite" ON)
option(LIGHTLOC_BUILD_TOOLS "Build the lightloc CLI and benchmarks" ON)
# The libFuzzer targets of tests/fuzz (`make fuzz`, docs/testing.md); a separate clang build.
option(LIGHTLOC_FUZZ "Build the libFuzzer targets (clang, ASan + UBSan)" OFF)
if(LIGHTLOC_FUZZ)
  if(NOT CMAKE_CXX_COMPILER_ID MATCHES "Clang")
    message(FATAL_ERROR "LIGHTLOC_FUZZ=ON needs clang (libFuzzer): configure with CC=clang CXX=clang++")
  endif()
  # Every library is instrumented, so the fuzzer sees its coverage and the sanitizers its bugs; a
  # UBSan report aborts (a finding) instead of printing and going on. Only the targets link
  # libFuzzer's main (tests/fuzz/CMakeLists.txt).
  add_compile_options(-fsanitize=address,undefined,fuzzer-no-link -fno-sanitize-recover=undefined
                      -fno-omit-frame-pointer -g)
  add_link_options(-fsanitize=address,undefined)
endif()

find_package(Vulkan REQUIRED)
find_package(Threads REQUIRED)
find_package(Eigen3 3.4 REQUIRED NO_MODULE)
find_package(nlohmann_json 3 REQUIRED)

list(APPEND CMAKE_MODULE_PATH ${CMAKE_CURRENT_SOURCE_DIR}/cmake)
include(Shaders)

# base/: errors, the atomic file writer, environment reading; below every other layer.
add_subdirectory(base)

# Include paths and header-only dependencies shared by every layer above base/.
add_library(lightloc_headers INTERFACE)
target_include_directories(lightloc_headers INTERFACE
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}>
  $<BUILD_INTERFACE:${CMAKE_CURRENT_BINARY_DIR}/generated>)
target_link_libraries(lightloc_headers INTERFACE lightloc_base Threads::Threads Eigen3::Eigen nlohmann_json::nlohmann_json)

# The umbrella target applications link; each layer's CMakeLists.txt appends itself to it.
add_library(lightloc INTERFACE)
add_library(LightLoc::lightloc ALIAS lightloc)
target_link_libraries(lightloc INTERFACE lightloc_headers)

add_subdirectory(shaders)
add_subdirectory(runtime)
add_subdirectory(ops)
add_subdirectory(lightloc)

if(LIGHTLOC_BUILD_TOOLS)
  add_subdirectory(tools)
endif()
if(LIGHTLOC_BUILD_TESTS)
  enable_testing()
  include(Testing)
  add_subdirectory(tests)
elseif(LIGHTLOC_FUZZ)
  add_subdirectory(tests/fuzz)  # the fuzz build needs no GoogleTest
endif()
