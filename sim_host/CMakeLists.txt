# marv_sim: host plant simulator (double precision), sensors and the scenario parser.
# The plant and sensors are independent of the firmware's chain code on purpose (they are the
# test oracle for it); the scenario parser reads the mission keys through the robot's own
# mission loader (firmware/mission) and only the simulator-only keys itself.
add_library(marv_sim STATIC
  src/errors.c
  src/faults.c
  src/plant.c
  src/rng.c
  src/scenario.c
  src/sensors.c)
target_include_directories(marv_sim PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
set_target_properties(marv_sim PROPERTIES C_STANDARD 99 C_STANDARD_REQUIRED ON C_EXTENSIONS OFF)
marv_host_warnings(marv_sim)
target_compile_options(marv_sim PRIVATE -Wconversion)
target_link_libraries(marv_sim PUBLIC marv_mission m)

add_executable(marv_scenario_check src/scenario_check_main.c)
target_link_libraries(marv_scenario_check PRIVATE marv_sim)
set_target_properties(marv_scenario_check PROPERTIES C_STANDARD 99 C_STANDARD_REQUIRED ON
                                                     C_EXTENSIONS OFF)
marv_host_warnings(marv_scenario_check)
target_compile_options(marv_scenario_check PRIVATE -Wconversion)

# Batch mode: the plant and the real controller core (marv_core) in lockstep.
add_library(marv_sim_batch STATIC src/batch.c src/metrics.c)
target_link_libraries(marv_sim_batch PUBLIC marv_sim marv_core)
set_target_properties(marv_sim_batch PROPERTIES C_STANDARD 99 C_STANDARD_REQUIRED ON C_EXTENSIONS OFF)
marv_host_warnings(marv_sim_batch)
target_compile_options(marv_sim_batch PRIVATE -Wconversion)

# LCM log writer (same channels and types as a live run).
add_library(marv_sim_lcmlog STATIC src/lcmlog.c)
target_link_libraries(marv_sim_lcmlog PUBLIC marv_sim_batch marv_lcm_types)
set_target_properties(marv_sim_lcmlog PROPERTIES C_STANDARD 99 C_STANDARD_REQUIRED ON C_EXTENSIONS OFF)
marv_host_warnings(marv_sim_lcmlog)

# The program is called marv_sim; its CMake target is marv_sim_exe (marv_sim is the library).
add_executable(marv_sim_exe src/sim_main.c)
set_target_properties(marv_sim_exe PROPERTIES OUTPUT_NAME marv_sim C_STANDARD 99 C_EXTENSIONS OFF)
target_link_libraries(marv_sim_exe PRIVATE marv_sim_lcmlog)
marv_host_warnings(marv_sim_exe)

# Performance figures (tools/marv bench builds the release preset and runs this).
add_executable(marv_bench src/bench_main.c)
set_target_properties(marv_bench PROPERTIES C_STANDARD 99 C_EXTENSIONS OFF)
target_link_libraries(marv_bench PRIVATE marv_sim_batch)
marv_host_warnings(marv_bench)

# Live mode (real time on a CAN bus): needs the Linux port's transports and LCM.
add_library(marv_sim_live STATIC src/live.c)
target_link_libraries(marv_sim_live PUBLIC marv_sim_batch marv_linux_port marv_lcm_types)
set_target_properties(marv_sim_live PROPERTIES C_STANDARD 11 C_STANDARD_REQUIRED ON C_EXTENSIONS OFF)
marv_host_warnings(marv_sim_live)
target_link_libraries(marv_sim_exe PRIVATE marv_sim_live)
