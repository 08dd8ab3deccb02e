# The `gpu` flavour: LAMMPS built by scripts/setup-gpu.sh from Debian's source with the
# GPU package on OpenCL.  Its build tree has no usable CMake package (nothing is
# installed), so the library is imported here, and the style compiles against the
# source tree's headers (src/, src/GPU/, lib/gpu/) with exactly lib/gpu's defines.
set(LJBREAK_GPU_LAMMPS_BUILD "${CMAKE_SOURCE_DIR}/build/lammps-gpu/double" CACHE PATH
    "Build folder of the LAMMPS with the GPU package (liblammps.so, CMakeCache.txt)")
set(LJBREAK_GPU_LAMMPS_SRC "${CMAKE_SOURCE_DIR}/build/lammps-gpu/src" CACHE PATH
    "Source tree of that LAMMPS (cmake/, src/, lib/gpu/)")
foreach(needed "${LJBREAK_GPU_LAMMPS_BUILD}/liblammps.so" "${LJBREAK_GPU_LAMMPS_BUILD}/CMakeCache.txt"
               "${LJBREAK_GPU_LAMMPS_SRC}/lib/gpu/lal_base_atomic.h")
  if(NOT EXISTS "${needed}")
    message(FATAL_ERROR "No ${needed}: build the GPU LAMMPS first (scripts/setup.sh gpu)")
  endif()
endforeach()

load_cache("${LJBREAK_GPU_LAMMPS_BUILD}" READ_WITH_PREFIX LMP_ GPU_API GPU_PREC PKG_GPU PKG_PLUGIN)
if(NOT LMP_PKG_GPU OR NOT LMP_GPU_API STREQUAL "opencl")
  message(FATAL_ERROR "${LJBREAK_GPU_LAMMPS_BUILD} is not a LAMMPS with the GPU package on OpenCL")
endif()
set(prec_defines_double _DOUBLE_DOUBLE)
set(prec_defines_mixed _SINGLE_DOUBLE)
set(prec_defines_single _SINGLE_SINGLE)
set(LJBREAK_GPU_PREC "${LMP_GPU_PREC}")
set(LJBREAK_GPU_PREC_DEFINE "${prec_defines_${LMP_GPU_PREC}}")
message(STATUS "GPU package: OpenCL, ${LJBREAK_GPU_PREC} precision")

include("${LJBREAK_GPU_LAMMPS_BUILD}/LAMMPSConfigVersion.cmake")
set(LAMMPS_VERSION "${PACKAGE_VERSION}")
set(LAMMPS_DIR "${LJBREAK_GPU_LAMMPS_BUILD}")
find_package(OpenCL REQUIRED)
add_library(LAMMPS::lammps SHARED IMPORTED)
set_target_properties(LAMMPS::lammps PROPERTIES IMPORTED_LOCATION "${LJBREAK_GPU_LAMMPS_BUILD}/liblammps.so")

# ljbreak_add_gpu(TARGET): the device style, its kernel string and the GPU package's settings
function(ljbreak_add_gpu target)
  set(lib "${LJBREAK_GPU_LAMMPS_SRC}/lib/gpu")
  set(kernel_header "${CMAKE_BINARY_DIR}/lj_break_cl.h")
  set(kernel_sources "${lib}/lal_preprocessor.h" "${lib}/lal_aux_fun1.h"
                     "${CMAKE_SOURCE_DIR}/plugin/lal_lj_break.cu")
  # the GPU package's own step: the kernel source as a C string, compiled at run time
  # (its script splits the file list at spaces)
  string(JOIN " " kernel_files ${kernel_sources})
  add_custom_command(OUTPUT "${kernel_header}"
    COMMAND "${CMAKE_COMMAND}" "-DSOURCE_DIR=${LJBREAK_GPU_LAMMPS_SRC}/cmake" -DVARNAME=lj_break
            "-DHEADER_FILE=${kernel_header}" "-DSOURCE_FILES=${kernel_files}"
            -P "${LJBREAK_GPU_LAMMPS_SRC}/cmake/Modules/GenerateOpenCLHeader.cmake"
    DEPENDS ${kernel_sources}
    COMMENT "Generating the OpenCL kernel string lj_break_cl.h" VERBATIM)
  target_sources(${target} PRIVATE "${kernel_header}" plugin/pair_lj_break_gpu.cpp
                 plugin/lal_lj_break.cpp plugin/lal_lj_break_ext.cpp)
  target_include_directories(${target} BEFORE PRIVATE "${LJBREAK_GPU_LAMMPS_SRC}/src"
                             "${LJBREAK_GPU_LAMMPS_SRC}/src/GPU" "${lib}" "${CMAKE_BINARY_DIR}")
  target_compile_definitions(${target} PRIVATE LJBREAK_GPU USE_OPENCL ${LJBREAK_GPU_PREC_DEFINE}
                             MPI_GERYON GERYON_NUMA_FISSION UCL_NO_EXIT LAMMPS_SMALLBIG
                             LAMMPS_EXCEPTIONS)
  target_link_libraries(${target} PRIVATE OpenCL::OpenCL)
endfunction()
