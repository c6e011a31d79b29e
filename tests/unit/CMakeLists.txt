# One Check suite per firmware module: every tests/unit/test_*.c is its own ctest test.
find_package(PkgConfig REQUIRED)
pkg_check_modules(CHECK REQUIRED IMPORTED_TARGET check)

file(GLOB MARV_UNIT_TESTS CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/test_*.c)
list(FILTER MARV_UNIT_TESTS EXCLUDE REGEX "/test_fixed[^/]*\\.c$")
if(MARV_FIXED)
  # The module tests check the float core against float tolerances; the fixed-point tree runs
  # the Q16.16 shim's test and the fixed core's own (test_fixed*.c).
  file(GLOB MARV_UNIT_TESTS CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/test_q16.c
       ${CMAKE_CURRENT_SOURCE_DIR}/test_fixed*.c)
endif()
foreach(src ${MARV_UNIT_TESTS})
  get_filename_component(name ${src} NAME_WE)
  add_executable(${name} ${src})
  target_link_libraries(${name} PRIVATE marv_core PkgConfig::CHECK m)
  target_compile_definitions(${name} PRIVATE _DEFAULT_SOURCE) # M_PI in tests
  set_target_properties(${name} PROPERTIES C_STANDARD 99 C_EXTENSIONS OFF)
  marv_host_warnings(${name})
  add_test(NAME unit.${name} COMMAND ${name})
  set_tests_properties(unit.${name} PROPERTIES LABELS "unit" ENVIRONMENT "CK_FORK=yes")
endforeach()
