# Tests of the host mission module (firmware/mission): the loader (unit.mission_loader), the
# generator marv_mission_gen (unit.mission_gen: generated sources compiled with the firmware's
# strict flags, compared field by field with the loader's result; bad files exit 2) and the
# module's stand-alone CMake project (unit.mission_standalone).
find_package(PkgConfig REQUIRED)
pkg_check_modules(CHECK REQUIRED IMPORTED_TARGET check)

add_executable(mission_test_loader test_mission_loader.c)
set_target_properties(mission_test_loader PROPERTIES OUTPUT_NAME test_mission_loader
                                                     C_STANDARD 99 C_EXTENSIONS OFF)
target_link_libraries(mission_test_loader PRIVATE marv_mission PkgConfig::CHECK m)
target_compile_definitions(mission_test_loader PRIVATE
  MARV_SOURCE_DIR="${PROJECT_SOURCE_DIR}" MARV_TEST_TMPDIR="${CMAKE_CURRENT_BINARY_DIR}")
marv_host_warnings(mission_test_loader)
add_test(NAME unit.mission_loader COMMAND mission_test_loader)
set_tests_properties(unit.mission_loader PROPERTIES LABELS "unit" ENVIRONMENT "CK_FORK=yes")

# Generated at build time, as a firmware build would: one scenario file, one mission file.
set(MARV_GEN_DIR ${CMAKE_CURRENT_BINARY_DIR}/generated)
set(MARV_GEN_SOURCES)
foreach(pair "paper_a_perp=mission_paper_a_perp" "mission_polyline_reverse=mission_polyline")
  string(REPLACE "=" ";" pair "${pair}")
  list(GET pair 0 file)
  list(GET pair 1 symbol)
  set(out ${MARV_GEN_DIR}/${symbol}.c)
  add_custom_command(OUTPUT ${out}
    COMMAND ${CMAKE_COMMAND} -E make_directory ${MARV_GEN_DIR}
    COMMAND $<TARGET_FILE:marv_mission_gen> ${PROJECT_SOURCE_DIR}/scenarios/${file}.json
            --out ${out} --name ${symbol}
    DEPENDS marv_mission_gen ${PROJECT_SOURCE_DIR}/scenarios/${file}.json
    COMMENT "marv_mission_gen ${file}.json -> ${symbol}.c" VERBATIM)
  list(APPEND MARV_GEN_SOURCES ${out})
endforeach()

# The generated sources under the firmware core's rules (C99, strict warnings, -Werror).
add_library(mission_generated OBJECT ${MARV_GEN_SOURCES})
target_include_directories(mission_generated PRIVATE ${PROJECT_SOURCE_DIR}/firmware/include)
set_target_properties(mission_generated PROPERTIES C_STANDARD 99 C_STANDARD_REQUIRED ON
                                                   C_EXTENSIONS OFF)
marv_strict_warnings(mission_generated)

add_executable(mission_test_gen test_mission_gen.c $<TARGET_OBJECTS:mission_generated>)
set_target_properties(mission_test_gen PROPERTIES OUTPUT_NAME test_mission_gen
                                                  C_STANDARD 99 C_EXTENSIONS OFF)
target_link_libraries(mission_test_gen PRIVATE marv_mission PkgConfig::CHECK m)
target_compile_definitions(mission_test_gen PRIVATE
  MARV_SOURCE_DIR="${PROJECT_SOURCE_DIR}" MARV_TEST_TMPDIR="${CMAKE_CURRENT_BINARY_DIR}"
  MARV_MISSION_GEN_EXE="$<TARGET_FILE:marv_mission_gen>")
target_compile_definitions(mission_test_gen PRIVATE _POSIX_C_SOURCE=200809L)
marv_host_warnings(mission_test_gen)
add_test(NAME unit.mission_gen COMMAND mission_test_gen)
set_tests_properties(unit.mission_gen PROPERTIES LABELS "unit" ENVIRONMENT "CK_FORK=yes")

# firmware/mission as a project of its own (how a cross build gets its host tools): it
# configures and builds with the host compiler, and its generator writes the same file.
add_test(NAME unit.mission_standalone
  COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/standalone.sh
    --cmake ${CMAKE_COMMAND} --generator ${CMAKE_GENERATOR}
    --source ${PROJECT_SOURCE_DIR} --work ${CMAKE_CURRENT_BINARY_DIR}/standalone
    --expect ${MARV_GEN_DIR}/mission_paper_a_perp.c)
set_tests_properties(unit.mission_standalone PROPERTIES LABELS "unit" TIMEOUT 300)

# The rule of firmware/ (no heap): no object of the firmware libraries or of the firmware
# programs built here references malloc/calloc/realloc/free (nm -u), and no source under
# firmware/ calls them outside comments (also the Cortex-M port, which is not built here).
find_program(MARV_NO_HEAP_NM NAMES nm)
if(MARV_NO_HEAP_NM)
  set(MARV_NO_HEAP_FILES $<TARGET_FILE:marv_core> $<TARGET_FILE:marv_mission>
                         $<TARGET_OBJECTS:marv_mission_gen>)
  foreach(t marv_core_c11 marv_core_c99)
    if(TARGET ${t})
      list(APPEND MARV_NO_HEAP_FILES $<TARGET_OBJECTS:${t}>)
    endif()
  endforeach()
  if(TARGET marv_linux_port)
    list(APPEND MARV_NO_HEAP_FILES $<TARGET_FILE:marv_linux_port>)
  endif()
  foreach(t marv_controller marv_codec)
    if(TARGET ${t})
      list(APPEND MARV_NO_HEAP_FILES $<TARGET_OBJECTS:${t}>)
    endif()
  endforeach()
  add_test(NAME unit.firmware_no_heap
    COMMAND sh ${CMAKE_CURRENT_SOURCE_DIR}/no_heap_check.sh ${MARV_NO_HEAP_NM} ${CMAKE_C_COMPILER}
            ${PROJECT_SOURCE_DIR}/firmware ${MARV_NO_HEAP_FILES}
    COMMAND_EXPAND_LISTS)
  set_tests_properties(unit.firmware_no_heap PROPERTIES LABELS "unit")
endif()
