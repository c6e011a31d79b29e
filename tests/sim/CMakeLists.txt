# Check suites of the host simulator library: every tests/sim/test_*.c is ctest sim.test_<name>.
find_package(PkgConfig REQUIRED)
pkg_check_modules(CHECK REQUIRED IMPORTED_TARGET check)

file(GLOB MARV_SIM_TESTS CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/test_*.c)
foreach(src ${MARV_SIM_TESTS})
  get_filename_component(name ${src} NAME_WE)
  set(target sim_${name})
  add_executable(${target} ${src})
  set_target_properties(${target} PROPERTIES OUTPUT_NAME ${name} C_STANDARD 99 C_EXTENSIONS OFF)
  target_link_libraries(${target} PRIVATE marv_sim_batch PkgConfig::CHECK m)
  target_compile_definitions(${target} PRIVATE
    MARV_SCENARIO_CHECK_EXE="$<TARGET_FILE:marv_scenario_check>"
    MARV_SIM_TEST_TMPDIR="${CMAKE_CURRENT_BINARY_DIR}")
  add_dependencies(${target} marv_scenario_check)
  marv_host_warnings(${target})
  target_compile_options(${target} PRIVATE -Wconversion)
  add_test(NAME sim.${name} COMMAND ${target})
  set_tests_properties(sim.${name} PROPERTIES LABELS "sim" ENVIRONMENT "CK_FORK=yes")
endforeach()
