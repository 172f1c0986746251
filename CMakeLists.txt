cmake_minimum_required(VERSION 3.22)
project(funco LANGUAGES C CXX)

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
if(NOT CMAKE_BUILD_TYPE)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "" FORCE)
endif()
# FUNCO_NATIVE (what `make` configures): -march=native, the building machine's vector units (the AVX-512 GEMM
# kernels of models/nn). Off, the build targets the compiler's default x86-64 and runs on any x86-64 CPU, with the
# AVX-512 kernels compiled out (their tests skip).
option(FUNCO_NATIVE "optimise for the building machine's CPU (-march=native)" OFF)
set(funco_arch "")
if(FUNCO_NATIVE)
  set(funco_arch " -march=native")
endif()
set(CMAKE_CXX_FLAGS_RELEASE "-O3${funco_arch} -DNDEBUG")
set(CMAKE_CXX_FLAGS_RELWITHDEBINFO "-O2 -g${funco_arch} -DNDEBUG")
# The sanitizer build (`make test-asan`, the fuzz targets): every target instrumented, asserts on; without
# -fno-sanitize-recover UBSan only prints and the test still passes.
set(FUNCO_SANITIZE "" CACHE STRING "sanitizers for -fsanitize= (e.g. address,undefined); empty: none")
if(FUNCO_SANITIZE)
  set(CMAKE_CXX_FLAGS_DEBUG "-O1 -g")
  add_compile_options(-fsanitize=${FUNCO_SANITIZE} -fno-sanitize-recover=all -fno-omit-frame-pointer)
  add_link_options(-fsanitize=${FUNCO_SANITIZE})
endif()
# `make fuzz` (clang): libFuzzer's coverage instrumentation in every library; tests/fuzz links the fuzzer itself.
option(FUNCO_FUZZ "build the libFuzzer targets fuzz_<reader> (clang)" OFF)
if(FUNCO_FUZZ)
  add_compile_options(-fsanitize=fuzzer-no-link)
endif()
add_compile_options(-Wall -Wextra -Wno-unused-parameter)
# GCC 12 reports "may be used uninitialized" inside its own AVX-512 intrinsics when Eigen inlines them
# (GCC bug 105593): noise on every Eigen-heavy file.
if(CMAKE_CXX_COMPILER_ID STREQUAL "GNU")
  add_compile_options(-Wno-maybe-uninitialized)
endif()
# The same bug as a definite -Wuninitialized in Eigen's vectorised exp/log (ops_elementwise.cpp only).
set_source_files_properties(${CMAKE_SOURCE_DIR}/models/nn/ops_elementwise.cpp PROPERTIES COMPILE_OPTIONS -Wno-uninitialized)

find_package(Eigen3 REQUIRED NO_MODULE)
find_package(urdfdom REQUIRED)
find_package(assimp REQUIRED)
find_package(fcl REQUIRED)
find_package(CGAL REQUIRED)
find_package(OpenCV REQUIRED COMPONENTS core imgproc imgcodecs)
find_package(Simbody REQUIRED)
find_package(GTest REQUIRED)
find_package(CLI11 REQUIRED)
find_package(nlohmann_json REQUIRED)
find_package(yaml-cpp REQUIRED)
find_package(ZLIB REQUIRED)
find_package(OpenMP REQUIRED)
find_package(Threads REQUIRED)
# MuJoCo (C API, Debian 12: libmujoco-dev 2.2.2), the second engine of the grasp evaluation (eval/mujoco_sim.*).
# Found by path, which works whether or not the package ships a CMake config.
# MPI (Open MPI on Debian: libopenmpi-dev) for data-parallel training under mpirun (pipeline/dist, docs/scaling.md).
# Optional: without it funco builds as before and refuses to run with more than one rank.
find_package(MPI COMPONENTS C QUIET)
find_path(MUJOCO_INCLUDE_DIR mujoco/mujoco.h REQUIRED)
find_library(MUJOCO_LIBRARY NAMES mujoco REQUIRED)

# One static library per area; sources are globbed so a new file needs no CMake edit.
# An area without sources yet becomes an interface library (headers only).
function(funco_area name)
  cmake_parse_arguments(A "" "" "DIRS;LINKS" ${ARGN})
  set(srcs "")
  foreach(d ${A_DIRS})
    file(GLOB s CONFIGURE_DEPENDS ${CMAKE_SOURCE_DIR}/${d}/*.cpp)
    list(APPEND srcs ${s})
  endforeach()
  if(srcs)
    add_library(${name} STATIC ${srcs})
    target_include_directories(${name} PUBLIC ${CMAKE_SOURCE_DIR})
    target_link_libraries(${name} PUBLIC ${A_LINKS})
  else()
    add_library(${name} INTERFACE)
    target_include_directories(${name} INTERFACE ${CMAKE_SOURCE_DIR})
    target_link_libraries(${name} INTERFACE ${A_LINKS})
  endif()
endfunction()

funco_area(funco_core   DIRS pipeline/core
           LINKS nlohmann_json::nlohmann_json Eigen3::Eigen Threads::Threads)
target_compile_definitions(funco_core PUBLIC FUNCO_SOURCE_DIR="${CMAKE_SOURCE_DIR}")
# The only code that includes mpi.h: rank, size, allreduce, broadcast (identity without mpirun).
if(MPI_C_FOUND)
  funco_area(funco_dist DIRS pipeline/dist LINKS funco_core MPI::MPI_C)
  target_compile_definitions(funco_dist PRIVATE FUNCO_HAVE_MPI=1)
else()
  message(STATUS "MPI not found: funco runs in one process only (install libopenmpi-dev for mpirun)")
  funco_area(funco_dist DIRS pipeline/dist LINKS funco_core)
endif()
funco_area(funco_nn     DIRS models/nn training
           LINKS funco_core OpenMP::OpenMP_CXX)
funco_area(funco_data   DIRS datasets/torch datasets/grasps
           LINKS funco_core Eigen3::Eigen ZLIB::ZLIB)
funco_area(funco_mesh   DIRS models/mesh
           LINKS funco_core Eigen3::Eigen assimp::assimp CGAL::CGAL)
funco_area(funco_render DIRS models/render
           LINKS funco_core ${OpenCV_LIBS})
funco_area(funco_hand   DIRS datasets/hand models/hand
           LINKS funco_core funco_mesh funco_render urdfdom::urdfdom_model console_bridge yaml-cpp)
funco_area(funco_object DIRS datasets/object models/object
           LINKS funco_core funco_mesh CGAL::CGAL ${OpenCV_LIBS} OpenMP::OpenMP_CXX)
funco_area(funco_eval   DIRS eval
           LINKS funco_hand funco_object ${Simbody_LIBRARIES} ${MUJOCO_LIBRARY})
target_include_directories(funco_eval SYSTEM PUBLIC ${MUJOCO_INCLUDE_DIR})
# Simbody 3.7's headers do not compile as C++20 (ambiguous rewritten operator==): the simulator's sources
# are C++17 and keep Simbody out of their public headers.
if(TARGET funco_eval)
  get_target_property(eval_type funco_eval TYPE)
  if(NOT eval_type STREQUAL "INTERFACE_LIBRARY")
    set_target_properties(funco_eval PROPERTIES CXX_STANDARD 17)
  endif()
endif()
# Grasp synthesis for any annotated hand (docs/design.md §8): approach sampling, closing, energy refinement.
funco_area(funco_synth  DIRS datasets/synth
           LINKS funco_hand funco_object funco_data fcl OpenMP::OpenMP_CXX)
# The FunCo-Grasp model (docs/design.md §10–11): MAF encoder, graph diffusion denoiser, training, DDIM sampling.
funco_area(funco_model  DIRS models/funco
           LINKS funco_nn funco_hand funco_object funco_data)
funco_area(funco_stages DIRS stages
           LINKS funco_dist funco_hand funco_object funco_nn funco_eval funco_data funco_synth funco_model)

file(GLOB cli_srcs CONFIGURE_DEPENDS ${CMAKE_SOURCE_DIR}/pipeline/cli/*.cpp)
add_executable(funco ${cli_srcs})
target_link_libraries(funco PRIVATE funco_stages CLI11::CLI11)
set_target_properties(funco PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR})

enable_testing()
add_subdirectory(tests)
