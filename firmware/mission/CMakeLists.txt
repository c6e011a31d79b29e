# marv_mission: the robot-side mission loader (host library, C99, stdio, no heap: every
# allocation from the caller's arena, marv_mission/arena.h) and the
# generator marv_mission_gen (mission file -> a C source with a const marv_mission_params).
# It does not depend on sim_host: the robot's programs link it instead of the simulator.
#
# Part of the marv build (firmware/CMakeLists.txt adds it for host builds), or a project of its
# own with the host compiler, e.g. for a Cortex-M cross build's host tools (ExternalProject):
#   cmake -S firmware/mission -B build-mission && cmake --build build-mission
# Stand-alone, it compiles the core sources it needs from firmware/src itself.
cmake_minimum_required(VERSION 3.20)

if(CMAKE_SOURCE_DIR STREQUAL CMAKE_CURRENT_SOURCE_DIR)
  project(marv_mission LANGUAGES C)
  set(MARV_MISSION_STANDALONE ON)
else()
  set(MARV_MISSION_STANDALONE OFF)
endif()

get_filename_component(MARV_MISSION_FIRMWARE_DIR ${CMAKE_CURRENT_SOURCE_DIR}/.. ABSOLUTE)
get_filename_component(MARV_MISSION_ROOT_DIR ${MARV_MISSION_FIRMWARE_DIR}/.. ABSOLUTE)

if(MARV_MISSION_STANDALONE)
  # the scalar of the core it compiles (the parent project sets it for the whole build)
  option(MARV_FIXED "The fixed-point (Q16.16) core" OFF)
  if(MARV_FIXED)
    add_compile_definitions(MARV_FIXED=1)
  endif()
endif()

if(NOT COMMAND marv_host_warnings)
  option(MARV_WERROR "Treat warnings as errors" ON)
  list(APPEND CMAKE_MODULE_PATH ${MARV_MISSION_ROOT_DIR}/cmake)
  include(MarvWarnings)
endif()

# The controller core (marv_mission_controller_config() and the module checks behind it).
if(NOT TARGET marv_core)
  file(GLOB MARV_MISSION_CORE_SOURCES CONFIGURE_DEPENDS ${MARV_MISSION_FIRMWARE_DIR}/src/*.c)
  add_library(marv_core STATIC ${MARV_MISSION_CORE_SOURCES})
  target_include_directories(marv_core PUBLIC ${MARV_MISSION_FIRMWARE_DIR}/include)
  set_target_properties(marv_core PROPERTIES C_STANDARD 99 C_STANDARD_REQUIRED ON
                                             C_EXTENSIONS OFF)
  marv_strict_warnings(marv_core)
  target_link_libraries(marv_core PUBLIC m)
endif()

add_library(marv_mission STATIC src/arena.c src/json.c src/io.c src/mission.c)
target_include_directories(marv_mission PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(marv_mission PUBLIC marv_core m)
set_target_properties(marv_mission PROPERTIES C_STANDARD 99 C_STANDARD_REQUIRED ON
                                              C_EXTENSIONS OFF)
# the firmware's rules (C99, the strict warning set, -Werror): it is firmware/ code, no heap
marv_strict_warnings(marv_mission)

add_executable(marv_mission_gen src/gen_main.c)
target_link_libraries(marv_mission_gen PRIVATE marv_mission)
set_target_properties(marv_mission_gen PROPERTIES C_STANDARD 99 C_STANDARD_REQUIRED ON
                                                  C_EXTENSIONS OFF)
marv_strict_warnings(marv_mission_gen)

if(MARV_MISSION_STANDALONE)
  install(TARGETS marv_mission_gen RUNTIME DESTINATION bin)
endif()
