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

# Cross builds for Arm Cortex-M (cmake/arm-none-eabi.cmake): start-up, board support, replay image.
if(CMAKE_CROSSCOMPILING AND CMAKE_SYSTEM_PROCESSOR STREQUAL "arm")
  add_subdirectory(port/cortex-m)
endif()

# Linux port (host only): CAN transports (SocketCAN, SLCAN) and the marv_codec tool.
if(NOT CMAKE_CROSSCOMPILING)
  add_subdirectory(port/linux)
endif()
