# marv_core: the controller library that runs on the robot. Pure C, no OS, no heap, no LCM/GLib.
file(GLOB MARV_CORE_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/*.c)
add_library(marv_core STATIC ${MARV_CORE_SOURCES})
target_include_directories(marv_core PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
set_target_properties(marv_core PROPERTIES C_STANDARD ${MARV_C_STANDARD} C_STANDARD_REQUIRED ON
                                           C_EXTENSIONS OFF)
marv_strict_warnings(marv_core)
if(NOT CMAKE_CROSSCOMPILING)
  target_link_libraries(marv_core PUBLIC m)
endif()
# The switches of best's ablation (best_no_<part>, docs/best.md): compiled in on the host,
# out of the Cortex-M builds (about 1 KiB of flash; a mission asking for one is refused there).
if(CMAKE_CROSSCOMPILING)
  set(_marv_best_ablation_default OFF)
else()
  set(_marv_best_ablation_default ON)
endif()
option(MARV_BEST_ABLATION "best's ablation switches in marv_core" ${_marv_best_ablation_default})
target_compile_definitions(marv_core PRIVATE MARV_BEST_ABLATION=$<BOOL:${MARV_BEST_ABLATION}>)
# On the microcontroller, code that runs once (the mission's mapping), is not in the node
# step's measured path (the SLCAN device's command handling), or orchestrates it (the node,
# the controller's sequencing, the frame packers) is optimised for size: the flash budget.
# The numeric parts of the step (path, estimator, kinematic, dynamic, best, math) keep -O2.
# The kinematic law's module is small and runs once a step: -Os too (its share of the step is
# a few hundred instructions; the flash it frees keeps the image in its budget).
# Measured on the M4F (tools/marv bench, 2026-12-18): flash 49,108 B, RAM 8,120 B, node step
# 11,954 (paper) / 15,817 (best) instructions, goal <= 49,152 B, 8,192 B, 12,000 / 20,000.
if(CMAKE_CROSSCOMPILING)
  set_source_files_properties(src/marv_mission.c src/marv_slcan.c src/marv_protocol.c src/marv_node.c
    src/marv_controller.c src/marv_kinematic.c PROPERTIES COMPILE_OPTIONS -Os)
endif()

# The test matrix's other standard: the same sources, strict flags, as C11 (C99 above, or the
# other way round when MARV_C_STANDARD=11). Built with everything, so a break fails the build.
if(NOT CMAKE_CROSSCOMPILING)
  if(MARV_C_STANDARD STREQUAL "99")
    set(MARV_OTHER_C_STANDARD 11)
  else()
    set(MARV_OTHER_C_STANDARD 99)
  endif()
  add_library(marv_core_c${MARV_OTHER_C_STANDARD} OBJECT ${MARV_CORE_SOURCES})
  target_include_directories(marv_core_c${MARV_OTHER_C_STANDARD} PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/include)
  set_target_properties(marv_core_c${MARV_OTHER_C_STANDARD} PROPERTIES
    C_STANDARD ${MARV_OTHER_C_STANDARD} C_STANDARD_REQUIRED ON C_EXTENSIONS OFF)
  marv_strict_warnings(marv_core_c${MARV_OTHER_C_STANDARD})
  target_compile_definitions(marv_core_c${MARV_OTHER_C_STANDARD} PRIVATE
    MARV_BEST_ABLATION=$<BOOL:${MARV_BEST_ABLATION}>)
endif()

# Cross builds for Arm Cortex-M (cmake/arm-none-eabi.cmake): start-up, board support, replay image.
if(CMAKE_CROSSCOMPILING AND CMAKE_SYSTEM_PROCESSOR STREQUAL "arm")
  add_subdirectory(port/cortex-m)
endif()

# Linux port (host only): CAN transports (SocketCAN, SLCAN) and the marv_codec tool.
if(NOT CMAKE_CROSSCOMPILING)
  add_subdirectory(port/linux)
endif()

# The mission loader and generator (host only; also a stand-alone project, see its file).
if(NOT CMAKE_CROSSCOMPILING)
  add_subdirectory(mission)
endif()
