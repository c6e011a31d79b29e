# LCM message types of marv (package `marv`), generated at build time with LCM's
# lcm_wrap_types into this folder's build tree; generated code is never committed.
#   C:      library marv_lcm_types (headers marv_<type>.h, plus marv_channels.h), links `lcm`
#   Python: ${MARV_LCM_PYTHON_DIR}/marv/*.py  (tools/marvtools/lcmtypes.py finds it)
#   Java:   marv_lcm_types.jar (when a JDK is found), for lcm-spy
file(GLOB MARV_LCM_FILES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.lcm)
list(SORT MARV_LCM_FILES)

set(MARV_LCM_C_DIR ${CMAKE_CURRENT_BINARY_DIR}/c)
set(MARV_LCM_PYTHON_DIR ${CMAKE_CURRENT_BINARY_DIR}/python CACHE INTERNAL "generated Python types")
set(MARV_LCM_JAVA_DIR ${CMAKE_CURRENT_BINARY_DIR}/java)
file(MAKE_DIRECTORY ${MARV_LCM_C_DIR} ${MARV_LCM_PYTHON_DIR} ${MARV_LCM_JAVA_DIR})

# --- C ---------------------------------------------------------------------------------------
lcm_wrap_types(C_SOURCES MARV_LCM_C_SOURCES C_HEADERS MARV_LCM_C_HEADERS
               DESTINATION ${MARV_LCM_C_DIR} ${MARV_LCM_FILES})
add_library(marv_lcm_types STATIC ${MARV_LCM_C_SOURCES} ${MARV_LCM_C_HEADERS})
target_include_directories(marv_lcm_types PUBLIC ${MARV_LCM_C_DIR} ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(marv_lcm_types PUBLIC lcm)
set_target_properties(marv_lcm_types PROPERTIES C_STANDARD 99 POSITION_INDEPENDENT_CODE ON)

# --- Python ----------------------------------------------------------------------------------
lcm_wrap_types(PYTHON_SOURCES MARV_LCM_PYTHON_SOURCES
               DESTINATION ${MARV_LCM_PYTHON_DIR} ${MARV_LCM_FILES})
add_custom_target(marv_lcm_types_python ALL DEPENDS ${MARV_LCM_PYTHON_SOURCES})

# --- Java (lcm-spy needs a jar of the types) ---------------------------------------------------
find_package(Java COMPONENTS Development QUIET)
if(Java_FOUND AND MARV_LCM_JAR)
  include(UseJava)
  lcm_wrap_types(JAVA_SOURCES MARV_LCM_JAVA_SOURCES
                 DESTINATION ${MARV_LCM_JAVA_DIR} ${MARV_LCM_FILES})
  add_jar(marv_lcm_types_jar
          SOURCES ${MARV_LCM_JAVA_SOURCES}
          INCLUDE_JARS ${MARV_LCM_JAR}
          OUTPUT_NAME marv_lcm_types)
  set(MARV_HAVE_LCM_JAR ON CACHE INTERNAL "")
  message(STATUS "Java bindings: ${CMAKE_CURRENT_BINARY_DIR}/marv_lcm_types.jar")
else()
  set(MARV_HAVE_LCM_JAR OFF CACHE INTERNAL "")
  message(STATUS "Java bindings: skipped (no JDK found; install default-jdk-headless)")
endif()

# --- Check: C encode/decode and publish/subscribe over memq:// ---------------------------------
add_executable(check_lcm_types check_lcm_types.c)
target_link_libraries(check_lcm_types PRIVATE marv_lcm_types)
set_target_properties(check_lcm_types PROPERTIES C_STANDARD 99 C_EXTENSIONS OFF)
marv_host_warnings(check_lcm_types)
add_test(NAME lcm.types_c COMMAND check_lcm_types)
set_tests_properties(lcm.types_c PROPERTIES LABELS "lcm")
