# Cross tests (host build): the Cortex-M replay. marv_replay_record records the paper scenario in
# closed loop on the host; run_replay.sh builds the Cortex-M image with that recording in a
# separate cross build tree (cmake/arm-none-eabi.cmake) and runs it under qemu-system-arm.
# And the SLCAN echo: run_slcan_echo.sh builds marv_slcan_echo (the core's SLCAN device on the
# board's UART), runs it under qemu in real time with UART0 on a pty, and slcan_echo_host (the
# Linux SLCAN transport) checks 200 round trips and measures them.
# See docs/microcontroller.md. Skipped (exit 77) without arm-none-eabi-gcc or qemu-system-arm.
add_executable(marv_replay_record record_main.c)
target_include_directories(marv_replay_record PRIVATE
  ${PROJECT_SOURCE_DIR}/firmware/port/cortex-m/include)
target_link_libraries(marv_replay_record PRIVATE marv_core m)
set_target_properties(marv_replay_record PROPERTIES C_STANDARD 99 C_EXTENSIONS OFF)
target_compile_definitions(marv_replay_record PRIVATE _DEFAULT_SOURCE)
marv_host_warnings(marv_replay_record)

# test name suffix -> MARV_ARM_CPU
# The fixed-point tree (MARV_FIXED): its recorder runs the fixed core, and the Cortex-M0+
# image built with the fixed core must give the same outputs (integer arithmetic: exactly).
if(MARV_FIXED)
  add_test(NAME cross.cortex_m0_fixed_replay
    COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/run_replay.sh
      --cpu cortex-m0plus --fixed ON
      --recorder $<TARGET_FILE:marv_replay_record>
      --source ${PROJECT_SOURCE_DIR}
      --work ${CMAKE_CURRENT_BINARY_DIR}/work-cortex_m0_fixed
      --cmake ${CMAKE_COMMAND}
      --generator ${CMAKE_GENERATOR})
  set_tests_properties(cross.cortex_m0_fixed_replay PROPERTIES
    SKIP_RETURN_CODE 77 TIMEOUT 180 LABELS "cross")
  return()
endif()

set(_marv_cross_cpus "cortex_m4=cortex-m4" "cortex_m0=cortex-m0plus")
foreach(pair ${_marv_cross_cpus})
  string(REPLACE "=" ";" pair "${pair}")
  list(GET pair 0 name)
  list(GET pair 1 cpu)
  add_test(NAME cross.${name}_replay
    COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/run_replay.sh
      --cpu ${cpu}
      --recorder $<TARGET_FILE:marv_replay_record>
      --source ${PROJECT_SOURCE_DIR}
      --work ${CMAKE_CURRENT_BINARY_DIR}/work-${name}
      --cmake ${CMAKE_COMMAND}
      --generator ${CMAKE_GENERATOR})
  set_tests_properties(cross.${name}_replay PROPERTIES
    SKIP_RETURN_CODE 77 TIMEOUT 180 LABELS "cross")
endforeach()

# The host side of the SLCAN echo (Linux transport, C11 like the port's tests).
add_executable(slcan_echo_host slcan_echo_host.c)
target_link_libraries(slcan_echo_host PRIVATE marv_linux_port)
set_target_properties(slcan_echo_host PROPERTIES C_STANDARD 11 C_EXTENSIONS OFF)
marv_host_warnings(slcan_echo_host)

foreach(pair ${_marv_cross_cpus})
  string(REPLACE "=" ";" pair "${pair}")
  list(GET pair 0 name)
  list(GET pair 1 cpu)
  add_test(NAME cross.${name}_slcan_echo
    COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/run_slcan_echo.sh
      --cpu ${cpu}
      --host $<TARGET_FILE:slcan_echo_host>
      --source ${PROJECT_SOURCE_DIR}
      --work ${CMAKE_CURRENT_BINARY_DIR}/work-${name}-slcan
      --cmake ${CMAKE_COMMAND}
      --generator ${CMAKE_GENERATOR})
  # Real time under qemu: the checks do not depend on timing, only the printed figures do (a
  # loaded machine makes them slower).
  set_tests_properties(cross.${name}_slcan_echo PROPERTIES
    SKIP_RETURN_CODE 77 TIMEOUT 240 LABELS "cross")
  # The same with a 32-byte receive ring (about one frame) and 3 ms of busy work after each
  # frame (a long control step): during the back-to-back burst the ring fills while the main
  # loop is busy, again and again; reception holds instead of dropping (src/uart_common.c),
  # and every answer must still come back, in order, with the F status clean.
  add_test(NAME cross.${name}_slcan_echo_small_ring
    COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/run_slcan_echo.sh
      --cpu ${cpu}
      --host $<TARGET_FILE:slcan_echo_host>
      --source ${PROJECT_SOURCE_DIR}
      --work ${CMAKE_CURRENT_BINARY_DIR}/work-${name}-slcan-ring32
      --cmake ${CMAKE_COMMAND}
      --generator ${CMAKE_GENERATOR}
      --rx-ring 32 --busy-us 3000)
  set_tests_properties(cross.${name}_slcan_echo_small_ring PROPERTIES
    SKIP_RETURN_CODE 77 TIMEOUT 240 LABELS "cross")
endforeach()

# The controller firmware marv_fw (both cores): the image is a real node (node, protocol,
# controller step linked, no allocator, .bin/.hex), and its loopback build runs the default
# mission to the end without a fault under qemu. See run_fw.sh.
foreach(pair ${_marv_cross_cpus})
  string(REPLACE "=" ";" pair "${pair}")
  list(GET pair 0 name)
  list(GET pair 1 cpu)
  add_test(NAME cross.${name}_fw
    COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/run_fw.sh
      --cpu ${cpu} --source ${PROJECT_SOURCE_DIR} --work ${CMAKE_CURRENT_BINARY_DIR}/fw-${name}
      --cmake ${CMAKE_COMMAND} --generator ${CMAKE_GENERATOR})
  set_tests_properties(cross.${name}_fw PROPERTIES SKIP_RETURN_CODE 77 TIMEOUT 300 LABELS "cross")
endforeach()
