# Builds ljbreakplugin.so, the lj/break pair style, against one of two LAMMPS builds:
#   -DLJBREAK_LAMMPS=debian   Debian 12's liblammps-dev (29 Sep 2021, no PLUGIN package)
#   -DLJBREAK_LAMMPS=current  the PyPI `lammps` wheel (22 Jul 2025, PLUGIN package);
#                             point CMAKE_PREFIX_PATH at <site-packages>/lammps/cmake
#   -DLJBREAK_LAMMPS=gpu      the LAMMPS that `scripts/setup.sh gpu` builds with the GPU
#                             package (OpenCL): also lj/break/gpu; LJBREAK_GPU_LAMMPS_BUILD
#                             names its build folder, LJBREAK_GPU_LAMMPS_SRC its source tree
cmake_minimum_required(VERSION 3.16)

if(CMAKE_SOURCE_DIR STREQUAL CMAKE_BINARY_DIR)
  message(FATAL_ERROR "In-source builds are not allowed: use cmake -B build/<flavor>")
endif()

# the version's one place is the Python package's _version.py
file(STRINGS "${CMAKE_CURRENT_SOURCE_DIR}/python/ljbreak/_version.py" ljbreak_version_line
     REGEX "^__version__ = ")
string(REGEX MATCH "[0-9]+\\.[0-9]+\\.[0-9]+" ljbreak_version "${ljbreak_version_line}")
project(ljbreak VERSION ${ljbreak_version} LANGUAGES CXX)

set(LJBREAK_LAMMPS "current" CACHE STRING "LAMMPS build to compile against: debian, current or gpu")
set_property(CACHE LJBREAK_LAMMPS PROPERTY STRINGS debian current gpu)
if(NOT LJBREAK_LAMMPS MATCHES "^(debian|current|gpu)$")
  message(FATAL_ERROR "LJBREAK_LAMMPS must be 'debian', 'current' or 'gpu', not '${LJBREAK_LAMMPS}'")
endif()

set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
if(NOT CMAKE_BUILD_TYPE)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

# the C++ bindings of MPI are never used; skipping them avoids Open MPI's deprecated headers
set(MPI_CXX_SKIP_MPICXX TRUE)
find_package(MPI REQUIRED COMPONENTS CXX)
if(LJBREAK_LAMMPS STREQUAL "current" AND NOT LAMMPS_DIR)
  # The wheel's LAMMPSConfig.cmake sits one folder too shallow (site-packages/lammps/
  # cmake/LAMMPS) for the four levels its targets file climbs to find its prefix.
  # Mirror it at the depth it expects, over links to the wheel's files.
  set(LJBREAK_WHEEL_DIR "" CACHE PATH "The lammps package folder of the PyPI wheel (site-packages/lammps)")
  if(NOT LJBREAK_WHEEL_DIR)
    find_program(LJBREAK_PYTHON NAMES python3 python REQUIRED)
    execute_process(COMMAND "${LJBREAK_PYTHON}" -c "import os, lammps; print(os.path.dirname(lammps.__file__))"
                    OUTPUT_VARIABLE wheel_dir OUTPUT_STRIP_TRAILING_WHITESPACE RESULT_VARIABLE found_wheel)
    if(NOT found_wheel EQUAL 0)
      message(FATAL_ERROR "No lammps Python module for ${LJBREAK_PYTHON}: set LJBREAK_WHEEL_DIR or LAMMPS_DIR")
    endif()
    set(LJBREAK_WHEEL_DIR "${wheel_dir}" CACHE PATH "The lammps package folder of the PyPI wheel" FORCE)
  endif()
  if(NOT EXISTS "${LJBREAK_WHEEL_DIR}/cmake/LAMMPS/LAMMPSConfig.cmake")
    message(FATAL_ERROR "LJBREAK_WHEEL_DIR=${LJBREAK_WHEEL_DIR} holds no cmake/LAMMPS/LAMMPSConfig.cmake")
  endif()
  set(shim "${CMAKE_BINARY_DIR}/lammps-wheel")
  file(MAKE_DIRECTORY "${shim}/lib/cmake")
  file(COPY "${LJBREAK_WHEEL_DIR}/cmake/LAMMPS" DESTINATION "${shim}/lib/cmake")
  foreach(item lmp liblammps.so.0 phana include)
    if(EXISTS "${LJBREAK_WHEEL_DIR}/${item}")
      file(CREATE_LINK "${LJBREAK_WHEEL_DIR}/${item}" "${shim}/${item}" SYMBOLIC)
    endif()
  endforeach()
  set(LAMMPS_DIR "${shim}/lib/cmake/LAMMPS")
endif()
if(LJBREAK_LAMMPS STREQUAL "gpu")
  include(cmake/ljbreak_gpu.cmake)
else()
  find_package(LAMMPS REQUIRED CONFIG)
endif()
# LAMMPS_VERSION reads 20210929 (Debian) or 2025.7.22.4 (wheel): reduce both to
# yyyymmdd for version tests in the code, and to LAMMPS's "22 Jul 2025" string
if(LAMMPS_VERSION MATCHES "^([0-9][0-9][0-9][0-9])([0-9][0-9])([0-9][0-9])$")
  set(lmp_year ${CMAKE_MATCH_1})
  math(EXPR lmp_month "${CMAKE_MATCH_2}")
  math(EXPR lmp_day "${CMAKE_MATCH_3}")
elseif(LAMMPS_VERSION MATCHES "^([0-9][0-9][0-9][0-9])\\.([0-9]+)\\.([0-9]+)")
  set(lmp_year ${CMAKE_MATCH_1})
  set(lmp_month ${CMAKE_MATCH_2})
  set(lmp_day ${CMAKE_MATCH_3})
else()
  message(FATAL_ERROR "Unrecognised LAMMPS version '${LAMMPS_VERSION}'")
endif()
math(EXPR LJBREAK_LAMMPS_VERSION_NUMBER "${lmp_year} * 10000 + ${lmp_month} * 100 + ${lmp_day}")
set(month_names Jan Feb Mar Apr May Jun Jul Aug Sep Oct Nov Dec)
math(EXPR month_index "${lmp_month} - 1")
list(GET month_names ${month_index} lmp_month_name)
set(LJBREAK_LAMMPS_VERSION_STRING "${lmp_day} ${lmp_month_name} ${lmp_year}")
message(STATUS "LAMMPS ${LJBREAK_LAMMPS_VERSION_STRING} (${LJBREAK_LAMMPS_VERSION_NUMBER}) from ${LAMMPS_DIR}")

add_library(ljbreakplugin MODULE
  plugin/ljbreakplugin.cpp
  plugin/pair_lj_break.cpp
  plugin/fix_lj_break_bonds.cpp
  plugin/compute_lj_break_atom.cpp
  plugin/ljbreak_deck.cpp)
set_target_properties(ljbreakplugin PROPERTIES PREFIX "" SUFFIX ".so")
target_link_libraries(ljbreakplugin PRIVATE LAMMPS::lammps MPI::MPI_CXX)
target_compile_definitions(ljbreakplugin PRIVATE OMPI_SKIP_MPICXX MPICH_SKIP_MPICXX)
# errors name their source as LAMMPS's do (plugin/pair_lj_break.cpp:123), not by the
# checkout's absolute path (GCC 8, Clang 10 and later)
include(CheckCXXCompilerFlag)
check_cxx_compiler_flag("-fmacro-prefix-map=a=b" LJBREAK_HAVE_MACRO_PREFIX_MAP)
if(LJBREAK_HAVE_MACRO_PREFIX_MAP)
  target_compile_options(ljbreakplugin PRIVATE "-fmacro-prefix-map=${CMAKE_SOURCE_DIR}/=")
endif()

if(LJBREAK_LAMMPS STREQUAL "debian")
  # liblammps-dev lacks the bundled fmt headers that its utils.h includes (and most
  # src/*.h); the same version's source package has them.
  set(LJBREAK_DEBIAN_SRC "${CMAKE_BINARY_DIR}/lammps-src" CACHE PATH
      "Unpacked headers of Debian's LAMMPS source package (holds src/pair.h, src/fmt/)")
  if(NOT EXISTS "${LJBREAK_DEBIAN_SRC}/src/fmt/format.h")
    message(STATUS "Fetching the headers of Debian's LAMMPS source package into ${LJBREAK_DEBIAN_SRC}")
    execute_process(COMMAND bash "${CMAKE_SOURCE_DIR}/scripts/fetch-debian-headers.sh" "${LJBREAK_DEBIAN_SRC}"
                    RESULT_VARIABLE fetch_result)
    if(NOT fetch_result EQUAL 0)
      message(FATAL_ERROR "Could not fetch Debian's LAMMPS source headers (see above)")
    endif()
  endif()
  target_include_directories(ljbreakplugin BEFORE PRIVATE "${LJBREAK_DEBIAN_SRC}/src")
elseif(LJBREAK_LAMMPS STREQUAL "gpu")
  ljbreak_add_gpu(ljbreakplugin)
else()
  # the wheel's config exports <prefix>/include, its headers sit in include/lammps
  get_target_property(lammps_includes LAMMPS::lammps INTERFACE_INCLUDE_DIRECTORIES)
  foreach(dir IN LISTS lammps_includes)
    if(EXISTS "${dir}/lammps/pair.h")
      target_include_directories(ljbreakplugin PRIVATE "${dir}/lammps")
    endif()
  endforeach()
endif()

# version and git revision for the plugin's info string
execute_process(COMMAND git rev-parse --short=12 HEAD
                WORKING_DIRECTORY "${CMAKE_SOURCE_DIR}"
                OUTPUT_VARIABLE LJBREAK_GIT_REVISION OUTPUT_STRIP_TRAILING_WHITESPACE
                ERROR_QUIET)
if(NOT LJBREAK_GIT_REVISION)
  set(LJBREAK_GIT_REVISION "unknown")
endif()
execute_process(COMMAND git status --porcelain --untracked-files=no
                WORKING_DIRECTORY "${CMAKE_SOURCE_DIR}"
                OUTPUT_VARIABLE git_dirty OUTPUT_STRIP_TRAILING_WHITESPACE ERROR_QUIET)
if(git_dirty)
  string(APPEND LJBREAK_GIT_REVISION "-dirty")
endif()
configure_file(plugin/ljbreak_version.h.in "${CMAKE_BINARY_DIR}/ljbreak_version.h" @ONLY)
target_include_directories(ljbreakplugin PRIVATE "${CMAKE_BINARY_DIR}")

# Installation: the Python package, with the plugin and the deck inside it, where the
# LAMMPS it was built for finds them. A wheel (pip install ., scikit-build-core): its
# platlib; the wheel's lmp finds the plugin through the package's "lammps.plugins" entry
# point. Otherwise (cmake --install, e.g. --prefix /usr/local for Debian's LAMMPS):
# <prefix>/lib/python3.X/dist-packages, which for /usr/local Debian's python3 and the python
# command of its lmp have on sys.path (another prefix: PYTHONPATH=<that folder>).
if(SKBUILD)
  set(LJBREAK_PYTHON_DIR "${SKBUILD_PLATLIB_DIR}")
else()
  if(NOT LJBREAK_PYTHON_DIR)  # -DLJBREAK_PYTHON_DIR=... puts it elsewhere under the prefix
    find_package(Python3 REQUIRED COMPONENTS Interpreter)
    set(LJBREAK_PYTHON_DIR "lib/python${Python3_VERSION_MAJOR}.${Python3_VERSION_MINOR}/dist-packages")
  endif()
  install(DIRECTORY python/ljbreak DESTINATION "${LJBREAK_PYTHON_DIR}"
          PATTERN "__pycache__" EXCLUDE PATTERN "*.in" EXCLUDE)
endif()
install(TARGETS ljbreakplugin LIBRARY DESTINATION "${LJBREAK_PYTHON_DIR}/ljbreak/plugin")
# the deck: its entry file soil_layer.in, the include files it finds beside itself and the
# sh rule its -var resume runs (resume_point.sh)
file(GLOB LJBREAK_DECK_FILES CONFIGURE_DEPENDS "${CMAKE_CURRENT_SOURCE_DIR}/inputs/*.in"
     "${CMAKE_CURRENT_SOURCE_DIR}/inputs/*.sh")
install(FILES ${LJBREAK_DECK_FILES} DESTINATION "${LJBREAK_PYTHON_DIR}/ljbreak/data")
configure_file(python/ljbreak/_build_info.py.in "${CMAKE_BINARY_DIR}/_build_info.py" @ONLY)
install(FILES "${CMAKE_BINARY_DIR}/_build_info.py" DESTINATION "${LJBREAK_PYTHON_DIR}/ljbreak")
