cmake_minimum_required(VERSION 3.20)
project(marv VERSION 0.1.0 LANGUAGES C)

# The firmware core is plain C99; a C11 build of the same sources is part of the test matrix.
set(MARV_C_STANDARD 99 CACHE STRING "C standard for the firmware core (99 or 11)")
set_property(CACHE MARV_C_STANDARD PROPERTY STRINGS 99 11)
option(MARV_WERROR "Treat warnings as errors" ON)
# The scalar of the whole build (firmware/include/marv/marv_types.h): OFF float32, ON the
# fixed-point core (Q16.16, docs/fixed-point.md). Every target is built with it: the core, the
# mission loader, the Linux programs and the simulator that runs the core in batch mode.
# Default: ON for a Cortex-M0/M0+ (no FPU: the soft-float step costs about 210,000
# instructions there), OFF everywhere else.
set(_marv_fixed_default OFF)
if(CMAKE_CROSSCOMPILING AND MARV_ARM_CPU MATCHES "^cortex-m0")
  set(_marv_fixed_default ON)
endif()
option(MARV_FIXED "Build the fixed-point (Q16.16) core instead of the float one" ${_marv_fixed_default})
if(MARV_FIXED)
  add_compile_definitions(MARV_FIXED=1)
endif()

set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
list(APPEND CMAKE_MODULE_PATH "${CMAKE_CURRENT_SOURCE_DIR}/cmake")
include(MarvWarnings)

# Host-only parts (simulator, LCM, tests, tools) are skipped when cross-compiling.
if(CMAKE_CROSSCOMPILING)
  set(MARV_HOST OFF)
else()
  set(MARV_HOST ON)
endif()

add_subdirectory(firmware)

if(MARV_HOST)
  enable_testing()
  include(MarvLcm)          # finds LCM 1.5 from the project-local .venv
  add_subdirectory(lcm_types)
  add_subdirectory(sim_host)
  add_subdirectory(tests)
  add_subdirectory(tests/cross)   # Cortex-M replay under qemu (docs/microcontroller.md)
  if(NOT MARV_FIXED)
    # (the fixed-point tree is tested by its own tests/unit subset, its Cortex-M0 replay and
    # tests/python/test_fixed.py)
    # Fuzzing (docs/fuzzing.md): libFuzzer targets when the compiler is a clang with libFuzzer
    # (MARV_FUZZ, ON by default then), the regression replays with any compiler.
    add_subdirectory(tests/fuzz)
  endif()
endif()
