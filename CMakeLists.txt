cmake_minimum_required(VERSION 3.18)

# The version lives in one place, the public header; read it from there.
file(STRINGS "${CMAKE_CURRENT_SOURCE_DIR}/libstm/include/stm.h" _stm_version_lines
     REGEX "^#define STM_VERSION_(MAJOR|MINOR|PATCH) [0-9]+$")
foreach(_line IN LISTS _stm_version_lines)
  string(REGEX REPLACE "^#define STM_VERSION_([A-Z]+) ([0-9]+)$" "\\1;\\2" _kv "${_line}")
  list(GET _kv 0 _k)
  list(GET _kv 1 _v)
  set(STM_VERSION_${_k} ${_v})
endforeach()

project(stm
  VERSION ${STM_VERSION_MAJOR}.${STM_VERSION_MINOR}.${STM_VERSION_PATCH}
  DESCRIPTION "Compression of deforming mesh animations"
  LANGUAGES C CXX)

include(GNUInstallDirs)

option(STM_BUILD_SHARED "Build the shared library" ON)
option(STM_BUILD_STATIC "Build the static library" ON)
option(STM_BUILD_TOOLS "Build the stm command-line tool" ON)
option(STM_BUILD_TESTS "Build the Catch2 tests" ON)
option(STM_BUILD_BENCH "Build the benchmarks" ON)
option(STM_WERROR "Treat warnings as errors" OFF)
option(STM_SANITIZE "Build with AddressSanitizer and UndefinedBehaviorSanitizer" OFF)
option(STM_FUZZ "Build the libFuzzer targets of fuzz/ (clang; scripts/fuzz.sh)" OFF)

set(STM_SHARED_DATA_DIR "${PROJECT_SOURCE_DIR}/../shared/data" CACHE PATH
  "Folder of the real animations (../shared/data) read by tests and benchmarks")

if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

set(CMAKE_C_STANDARD 99)
set(CMAKE_C_STANDARD_REQUIRED ON)
set(CMAKE_C_EXTENSIONS OFF)

if(STM_SANITIZE)
  add_compile_options(-fsanitize=address,undefined -fno-omit-frame-pointer -fno-sanitize-recover=undefined)
  add_link_options(-fsanitize=address,undefined)
endif()
if(STM_FUZZ)
  # Coverage instrumentation for libFuzzer everywhere; the targets add -fsanitize=fuzzer.
  add_compile_options(-fsanitize=fuzzer-no-link)
endif()

add_subdirectory(libstm)
# anim_io/ holds the PC2/MDD/OBJ readers and writers of the tool, the tests, the
# benchmarks and the Python bindings: built whatever STM_BUILD_TOOLS says.
add_subdirectory(anim_io)
if(STM_BUILD_TOOLS)
  add_subdirectory(tools)
endif()
option(STM_BUILD_EXAMPLES "Build the examples" ON)
if(STM_BUILD_EXAMPLES)
  add_subdirectory(examples)
endif()
if(STM_BUILD_BENCH)
  add_subdirectory(bench)
endif()
# --- Python package (issue #4): pip install . turns this on --------------------
option(STM_BUILD_PYTHON "Build the pystm Python extension (pybind11)" OFF)
if(STM_BUILD_PYTHON)
  add_subdirectory(bindings/python)
endif()
# --- end Python package ---------------------------------------------------------
if(STM_BUILD_TESTS)
  enable_testing()
  add_subdirectory(tests)
endif()

# --- ParaView plugin (issue #5): paraview_plugin/, needs Debian's paraview-dev -------
option(STM_BUILD_PARAVIEW "Build the ParaView reader/writer plugin (paraview_plugin/)" OFF)
if(STM_BUILD_PARAVIEW)
  add_subdirectory(paraview_plugin)
endif()
# --- end ParaView plugin ---------------------------------------------------------------
if(STM_BUILD_TESTS OR STM_FUZZ)
  add_subdirectory(fuzz)
endif()
