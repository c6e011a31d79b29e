# Linux port of the firmware (host only): CAN transports (SocketCAN, SLCAN) and marv_codec.
# C11 because <linux/can.h> uses an anonymous union (struct can_frame), which -pedantic
# rejects in C99; the core (marv_core) stays C99.
add_library(marv_linux_port STATIC can_transport.c socketcan.c slcan.c realtime.c)
target_include_directories(marv_linux_port PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(marv_linux_port PUBLIC marv_core)
set_target_properties(marv_linux_port PROPERTIES C_STANDARD 11 C_STANDARD_REQUIRED ON
                                                 C_EXTENSIONS OFF)
marv_host_warnings(marv_linux_port)

# marv_codec: pack/unpack from the command line (JSON lines), for the DBC cross-check.
add_executable(marv_codec codec_main.c)
target_link_libraries(marv_codec PRIVATE marv_core)
set_target_properties(marv_codec PROPERTIES C_STANDARD 11 C_STANDARD_REQUIRED ON
                                            C_EXTENSIONS OFF)
marv_host_warnings(marv_codec)

# marv_controller: the robot's Linux program, a thin main around marv_node (the core) and the
# Linux CAN transport. It reads mission (or scenario) files through the mission loader
# (firmware/mission) and links nothing of the simulator: ctest port.controller_no_simulator
# fails if any marv_sim_ symbol is in the binary.
add_executable(marv_controller controller_main.c)
set_target_properties(marv_controller PROPERTIES C_STANDARD 11 C_STANDARD_REQUIRED ON
                                                 C_EXTENSIONS OFF)
target_link_libraries(marv_controller PRIVATE marv_mission marv_linux_port marv_core)
marv_host_warnings(marv_controller)
