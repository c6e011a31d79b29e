# Toolchain file: bare-metal Arm Cortex-M with the GNU Arm Embedded toolchain (arm-none-eabi-gcc,
# newlib-nano). Used by the presets `cortex-m4` and `cortex-m0` (cmake/CrossPresets.json).
#
#   cmake -S . -B build/cortex-m4 -G Ninja -DCMAKE_TOOLCHAIN_FILE=cmake/arm-none-eabi.cmake \
#         -DMARV_ARM_CPU=cortex-m4 -DCMAKE_BUILD_TYPE=MinSizeRel
#
# MARV_ARM_CPU selects the core and its ABI:
#   cortex-m4      Cortex-M4F, -mcpu=cortex-m4 -mthumb -mfloat-abi=hard -mfpu=fpv4-sp-d16
#   cortex-m0plus  Cortex-M0+, -mcpu=cortex-m0plus -mthumb -mfloat-abi=soft (no FPU)
# Optional: MARV_ARM_TOOLCHAIN_DIR = directory holding arm-none-eabi-gcc (default: PATH).
#
# Every object is built with -ffunction-sections -fdata-sections (the link drops what is unused,
# -Wl,--gc-sections) and with -fstack-usage -fcallgraph-info=su (per-object .su/.ci files that
# tools/bench_cross.py turns into the worst-case stack). Executables get a map file from
# firmware/port/cortex-m/CMakeLists.txt. No start files: the port brings its own vector table
# and reset handler (firmware/port/cortex-m/src/startup.c).

set(CMAKE_SYSTEM_NAME Generic)
set(CMAKE_SYSTEM_PROCESSOR arm)

# The toolchain file is read again inside every try_compile project: forward the choice.
list(APPEND CMAKE_TRY_COMPILE_PLATFORM_VARIABLES MARV_ARM_CPU MARV_ARM_TOOLCHAIN_DIR)

if(NOT DEFINED MARV_ARM_CPU OR MARV_ARM_CPU STREQUAL "")
  if(DEFINED ENV{MARV_ARM_CPU} AND NOT "$ENV{MARV_ARM_CPU}" STREQUAL "")
    set(MARV_ARM_CPU "$ENV{MARV_ARM_CPU}")
  else()
    set(MARV_ARM_CPU cortex-m4)
  endif()
endif()
set(MARV_ARM_CPU "${MARV_ARM_CPU}" CACHE STRING "Target core: cortex-m4 (M4F, hard float) or cortex-m0plus (soft float)")
set_property(CACHE MARV_ARM_CPU PROPERTY STRINGS cortex-m4 cortex-m0plus)

if(MARV_ARM_CPU STREQUAL "cortex-m4")
  set(_marv_cpu_flags "-mcpu=cortex-m4 -mthumb -mfloat-abi=hard -mfpu=fpv4-sp-d16")
elseif(MARV_ARM_CPU STREQUAL "cortex-m0plus")
  set(_marv_cpu_flags "-mcpu=cortex-m0plus -mthumb -mfloat-abi=soft")
else()
  message(FATAL_ERROR "MARV_ARM_CPU must be cortex-m4 or cortex-m0plus, not '${MARV_ARM_CPU}'")
endif()

set(_marv_prefix arm-none-eabi-)
if(DEFINED MARV_ARM_TOOLCHAIN_DIR AND NOT MARV_ARM_TOOLCHAIN_DIR STREQUAL "")
  set(_marv_prefix "${MARV_ARM_TOOLCHAIN_DIR}/arm-none-eabi-")
endif()
set(CMAKE_C_COMPILER   ${_marv_prefix}gcc)
set(CMAKE_ASM_COMPILER ${_marv_prefix}gcc)
set(CMAKE_AR           ${_marv_prefix}ar CACHE FILEPATH "archiver")
set(CMAKE_RANLIB       ${_marv_prefix}ranlib CACHE FILEPATH "ranlib")
set(CMAKE_OBJCOPY      ${_marv_prefix}objcopy CACHE FILEPATH "objcopy")
set(CMAKE_OBJDUMP      ${_marv_prefix}objdump CACHE FILEPATH "objdump")
set(CMAKE_SIZE         ${_marv_prefix}size CACHE FILEPATH "size")

# Compiler checks link nothing (no start files, no syscalls on bare metal).
set(CMAKE_TRY_COMPILE_TARGET_TYPE STATIC_LIBRARY)

set(CMAKE_C_FLAGS_INIT
    "${_marv_cpu_flags} -ffunction-sections -fdata-sections -fstack-usage -fcallgraph-info=su")
set(CMAKE_ASM_FLAGS_INIT "${_marv_cpu_flags}")
# newlib-nano; -nostartfiles: our own reset handler; nothing here needs syscalls or a heap.
set(CMAKE_EXE_LINKER_FLAGS_INIT
    "${_marv_cpu_flags} --specs=nano.specs -nostartfiles -Wl,--gc-sections -Wl,--print-memory-usage")

# Never pick up host libraries or headers.
set(CMAKE_FIND_ROOT_PATH_MODE_PROGRAM NEVER)
set(CMAKE_FIND_ROOT_PATH_MODE_LIBRARY ONLY)
set(CMAKE_FIND_ROOT_PATH_MODE_INCLUDE ONLY)
set(CMAKE_FIND_ROOT_PATH_MODE_PACKAGE ONLY)
