# Finds LCM 1.5 from the PyPI wheel in the project-local virtual environment (.venv), which
# `tools/marv setup` creates. The wheel ships liblcm (shared and static), headers, lcm-gen,
# lcm.jar and a CMake package under <venv>/lib/python3.X/site-packages; that folder is the
# CMake prefix. No Python version is hard-coded: every python3* site-packages is tried.
#
# Honoured: an existing CMAKE_PREFIX_PATH or lcm_DIR (searched first), and the cache variable
# MARV_VENV (another virtual environment holding the lcm wheel).
#
# Result: imported targets `lcm` (shared) and `lcm-static`, lcm_wrap_types() from
# lcmUtilities.cmake, and
#   MARV_HAVE_LCM      ON
#   MARV_LCM_PREFIX    the prefix the package was found in (site-packages of the venv)
#   MARV_LCM_JAR       lcm.jar of the same package (for the Java bindings and lcm-spy)
#   MARV_LCM_BIN_DIR   folder with lcm-logger, lcm-spy, ... (the venv's bin/)
# Only host code may use these: the firmware core (marv_core) never links LCM or GLib.

set(MARV_VENV "${CMAKE_SOURCE_DIR}/.venv" CACHE PATH
    "Python virtual environment that holds the lcm wheel (created by tools/marv setup)")

# A cached lcm_DIR into a venv that was since recreated (e.g. another Python version) is stale.
if(lcm_DIR AND NOT EXISTS "${lcm_DIR}/lcmConfig.cmake")
  unset(lcm_DIR CACHE)
endif()

file(GLOB _marv_site_dirs LIST_DIRECTORIES true "${MARV_VENV}/lib/python3*/site-packages")
set(_marv_lcm_prefixes "")
foreach(_dir IN LISTS _marv_site_dirs)
  if(EXISTS "${_dir}/lib/lcm/cmake/lcmConfig.cmake")
    list(APPEND _marv_lcm_prefixes "${_dir}")
  endif()
endforeach()
# Appended, so a prefix the user already gave wins.
list(APPEND CMAKE_PREFIX_PATH ${_marv_lcm_prefixes})

# The package's lcm-static target names GLib2::glib without defining it (CMake 3.25 fails at
# generate time otherwise): provide it from Debian's libglib2.0-dev through pkg-config.
find_package(PkgConfig REQUIRED)
if(NOT TARGET GLib2::glib)
  pkg_check_modules(GLIB REQUIRED IMPORTED_TARGET GLOBAL glib-2.0)
  add_library(GLib2::glib ALIAS PkgConfig::GLIB)
endif()

find_package(lcm 1.5 QUIET)
if(NOT lcm_FOUND)
  message(SEND_ERROR
    "LCM 1.5 not found (looked in ${MARV_VENV}/lib/python3*/site-packages and the usual "
    "prefixes). Run `tools/marv setup` (creates .venv with the pinned lcm wheel), or pass "
    "-DMARV_VENV=<venv> or -DCMAKE_PREFIX_PATH=<prefix holding lib/lcm/cmake>.")
endif()
find_package(lcm 1.5 REQUIRED)
include(${LCM_USE_FILE})   # lcm_wrap_types, lcm_add_library

get_filename_component(MARV_LCM_PREFIX "${lcm_DIR}/../../.." ABSOLUTE)
get_target_property(MARV_LCM_JAR lcm-java JAR_FILE)
if(EXISTS "${MARV_VENV}/bin/lcm-logger")
  set(MARV_LCM_BIN_DIR "${MARV_VENV}/bin")
else()
  get_filename_component(MARV_LCM_BIN_DIR "${MARV_LCM_PREFIX}/bin" ABSOLUTE)
endif()
set(MARV_HAVE_LCM ON)
message(STATUS "LCM ${lcm_VERSION} from ${MARV_LCM_PREFIX}")

# Programs linked to `lcm` must find liblcm.so in the venv when run from the build tree (CMake
# adds the link directories of imported shared libraries to the build RPATH) and when installed.
set(CMAKE_BUILD_RPATH "${MARV_LCM_PREFIX}/lib")
set(CMAKE_INSTALL_RPATH_USE_LINK_PATH ON)

# Guard the rule that the firmware core stays free of LCM and GLib.
if(TARGET marv_core)
  get_target_property(_marv_core_libs marv_core LINK_LIBRARIES)
  if(_marv_core_libs MATCHES "(^|;)(lcm|lcm-static|GLib2::glib|PkgConfig::GLIB)(;|$)")
    message(FATAL_ERROR "marv_core must not link LCM or GLib (links: ${_marv_core_libs})")
  endif()
endif()
