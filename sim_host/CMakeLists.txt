# marv_sim: host plant simulator (double precision), sensors, JSON and scenario parsers.
# Independent of the firmware's chain code on purpose (it is the test oracle for it).
add_library(marv_sim STATIC
  src/errors.c
  src/json.c
  src/plant.c
  src/rng.c
  src/scenario.c
  src/sensors.c)
target_include_directories(marv_sim PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
set_target_properties(marv_sim PROPERTIES C_STANDARD 99 C_STANDARD_REQUIRED ON C_EXTENSIONS OFF)
marv_host_warnings(marv_sim)
target_compile_options(marv_sim PRIVATE -Wconversion)
target_link_libraries(marv_sim PUBLIC m)

add_executable(marv_scenario_check src/scenario_check_main.c)
target_link_libraries(marv_scenario_check PRIVATE marv_sim)
set_target_properties(marv_scenario_check PROPERTIES C_STANDARD 99 C_STANDARD_REQUIRED ON
                                                     C_EXTENSIONS OFF)
marv_host_warnings(marv_scenario_check)
target_compile_options(marv_scenario_check PRIVATE -Wconversion)
