# Tests of the Linux port: the CAN transports (SLCAN over a pty pair runs anywhere; SocketCAN
# skips with 77 where the kernel has no CAN, and runs for real where vcan0 exists, e.g. in the
# user-mode-linux guest), plus the protocol's integer-only and DBC cross-checks.
find_package(PkgConfig REQUIRED)
find_package(Threads REQUIRED)
if(NOT TARGET PkgConfig::CHECK)
  pkg_check_modules(CHECK REQUIRED IMPORTED_TARGET check)
endif()

foreach(name test_slcan test_socketcan test_slcand)
  add_executable(port_${name} ${name}.c)
  target_link_libraries(port_${name} PRIVATE marv_linux_port PkgConfig::CHECK Threads::Threads)
  set_target_properties(port_${name} PROPERTIES C_STANDARD 11 C_EXTENSIONS OFF)
  marv_host_warnings(port_${name})
  add_test(NAME port.${name} COMMAND port_${name})
  set_tests_properties(port.${name} PROPERTIES LABELS "port" SKIP_RETURN_CODE 77 TIMEOUT 120
                                               ENVIRONMENT "CK_FORK=yes")
endforeach()

# Where this host's kernel has no SocketCAN, port.test_socketcan and port.test_slcand skip (77);
# these run the same two suites inside a Linux guest that has vcan0 and slcan
# (tools/marvtools/guest.py: user-mode Linux, else QEMU); 77 (skip) when no guest can start.
#
# Under AddressSanitizer (the asan preset) the guest cannot run an ASan program: user-mode Linux
# maps its own pages inside the address range ASan reserves for its shadow memory ("Shadow
# memory range interleaves with an existing memory mapping"; the shadow's place is fixed at
# compile time). There the guest runs twins of the two suites built from the same sources with
# UndefinedBehaviorSanitizer only (-fno-sanitize=address, no recovery, like the rest of the
# tree), linked to twins of marv_core and marv_linux_port built the same way; the host still
# runs the ASan builds (port.test_socketcan / port.test_slcand skip here: no CAN in the kernel).
string(FIND "${CMAKE_C_FLAGS}" "-fsanitize=address" _marv_asan_at)
set(_marv_guest_prefix "port_")
if(_marv_asan_at GREATER -1 AND EXISTS "${MARV_VENV}/bin/python")
  set(_marv_noasan -fno-sanitize=address)
  get_target_property(_marv_core_src marv_core SOURCES)          # absolute (a glob)
  get_target_property(_marv_core_defs marv_core COMPILE_DEFINITIONS)
  add_library(marv_core_guest STATIC ${_marv_core_src})
  target_include_directories(marv_core_guest PUBLIC ${PROJECT_SOURCE_DIR}/firmware/include)
  target_compile_definitions(marv_core_guest PRIVATE ${_marv_core_defs})
  target_compile_options(marv_core_guest PRIVATE ${_marv_noasan})
  target_link_libraries(marv_core_guest PUBLIC m)
  set_target_properties(marv_core_guest PROPERTIES C_STANDARD ${MARV_C_STANDARD}
                                                   C_STANDARD_REQUIRED ON C_EXTENSIONS OFF)
  marv_strict_warnings(marv_core_guest)
  get_target_property(_marv_port_src marv_linux_port SOURCES)
  list(TRANSFORM _marv_port_src PREPEND "${PROJECT_SOURCE_DIR}/firmware/port/linux/")
  add_library(marv_linux_port_guest STATIC ${_marv_port_src})
  target_include_directories(marv_linux_port_guest PUBLIC
                             ${PROJECT_SOURCE_DIR}/firmware/port/linux/include)
  target_compile_options(marv_linux_port_guest PRIVATE ${_marv_noasan})
  target_link_libraries(marv_linux_port_guest PUBLIC marv_core_guest)
  set_target_properties(marv_linux_port_guest PROPERTIES C_STANDARD 11 C_STANDARD_REQUIRED ON
                                                         C_EXTENSIONS OFF)
  marv_host_warnings(marv_linux_port_guest)
  foreach(name test_socketcan test_slcand)
    add_executable(guest_${name} ${name}.c)
    target_link_libraries(guest_${name} PRIVATE marv_linux_port_guest PkgConfig::CHECK
                                                Threads::Threads)
    target_compile_options(guest_${name} PRIVATE ${_marv_noasan})
    target_link_options(guest_${name} PRIVATE ${_marv_noasan})
    set_target_properties(guest_${name} PROPERTIES C_STANDARD 11 C_EXTENSIONS OFF)
    marv_host_warnings(guest_${name})
  endforeach()
  set(_marv_guest_prefix "guest_")
endif()
if(EXISTS "${MARV_VENV}/bin/python")
  foreach(name test_socketcan test_slcand)
    add_test(NAME guest.port_${name}
             COMMAND "${MARV_VENV}/bin/python" -m marvtools.guest --timeout 300 --
                     "./${_marv_guest_prefix}${name}"
             WORKING_DIRECTORY ${CMAKE_CURRENT_BINARY_DIR})
    set_tests_properties(guest.port_${name} PROPERTIES LABELS "port;guest" SKIP_RETURN_CODE 77
                         TIMEOUT 360 RESOURCE_LOCK marv_guest
                         ENVIRONMENT "PYTHONPATH=${PROJECT_SOURCE_DIR}/tools;CK_FORK=yes")
  endforeach()
endif()

# The protocol packer must be integer-only: compile marv_protocol.c once more with the FPU/SSE
# registers forbidden, so any floating-point operation in it breaks the build.
include(CheckCCompilerFlag)
check_c_compiler_flag(-mgeneral-regs-only MARV_HAVE_GENERAL_REGS_ONLY)
if(MARV_HAVE_GENERAL_REGS_ONLY)
  add_library(marv_protocol_nofloat OBJECT ${PROJECT_SOURCE_DIR}/firmware/src/marv_protocol.c)
  target_include_directories(marv_protocol_nofloat PRIVATE ${PROJECT_SOURCE_DIR}/firmware/include)
  target_compile_options(marv_protocol_nofloat PRIVATE -mgeneral-regs-only)
  set_target_properties(marv_protocol_nofloat PROPERTIES C_STANDARD ${MARV_C_STANDARD}
                                                         C_EXTENSIONS OFF)
  marv_strict_warnings(marv_protocol_nofloat)
endif()

# DBC cross-check with cantools (tests/python/test_protocol_dbc.py), when the venv has
# cantools and pytest; otherwise `tools/marv test` runs it (or it skips with a reason).
set(_marv_py "${MARV_VENV}/bin/python")
if(EXISTS "${_marv_py}")
  execute_process(COMMAND "${_marv_py}" -c "import cantools, pytest"
                  RESULT_VARIABLE _marv_py_rc OUTPUT_QUIET ERROR_QUIET)
  if(_marv_py_rc EQUAL 0)
    add_test(NAME port.protocol_dbc
             COMMAND "${_marv_py}" -m pytest -q -p no:cacheprovider
                     ${PROJECT_SOURCE_DIR}/tests/python/test_protocol_dbc.py
             WORKING_DIRECTORY ${PROJECT_SOURCE_DIR})
    set_tests_properties(port.protocol_dbc PROPERTIES LABELS "port;python" TIMEOUT 300
                         ENVIRONMENT "MARV_BUILD_DIR=${CMAKE_BINARY_DIR}")
  else()
    message(STATUS "marv: ${MARV_VENV} lacks cantools/pytest; port.protocol_dbc not added")
  endif()
endif()

# The robot's program links no simulator code: `nm marv_controller` (and the mission library)
# must show no marv_sim_ symbol, and must show the node, the mission mapping and the controller
# step (so that a broken nm or an empty binary cannot pass).
find_program(MARV_NM NAMES nm)
if(MARV_NM)
  add_test(NAME port.controller_no_simulator
    COMMAND sh ${CMAKE_CURRENT_SOURCE_DIR}/symbols_check.sh ${MARV_NM}
            $<TARGET_FILE:marv_controller> $<TARGET_FILE:marv_mission>)
  set_tests_properties(port.controller_no_simulator PROPERTIES LABELS "port")
endif()
