cmake_minimum_required(VERSION 3.25)
project(rigcast VERSION 0.1.0 LANGUAGES CXX
        DESCRIPTION "Speech motion from facial markers onto game character rigs")

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

# -O2, not CMake's default -O3: GCC 12.2's SLP vectoriser at -O3 was seen to drop a
# double -> float -> double rounding (tests/io/c3d_test.cpp's float-exact takes came out
# unrounded). Writers rely on that rounding.
string(REPLACE "-O3" "-O2" CMAKE_CXX_FLAGS_RELEASE "${CMAKE_CXX_FLAGS_RELEASE}")

option(RIGCAST_WERROR "Treat compiler warnings as errors" OFF)
option(RIGCAST_BUILD_TESTS "Build the test suite" ON)
option(RIGCAST_BUILD_BENCH "Build the benchmarks" ON)
option(RIGCAST_FUZZ "Build libFuzzer targets (clang; address + undefined sanitizers)" OFF)
option(RIGCAST_SANITIZE "Build everything with address + undefined sanitizers" OFF)
set(RIGCAST_SHARED_DATA "${PROJECT_SOURCE_DIR}/../shared/data" CACHE PATH
    "Third-party conformance data (tests skip when absent)")
set(RIGCAST_TOOLS_DIR "${PROJECT_BINARY_DIR}/tools" CACHE PATH
    "Where the test suite finds node_modules/gltf-validator (scripts/bootstrap.sh installs it)")

include(GNUInstallDirs)

find_package(Eigen3 3.4 REQUIRED CONFIG)
find_package(nlohmann_json REQUIRED CONFIG)
find_package(CLI11 REQUIRED CONFIG)
find_package(TBB REQUIRED CONFIG)
find_package(TinyGLTF REQUIRED CONFIG)
find_package(assimp 5.2 REQUIRED CONFIG)
find_package(OpenMesh REQUIRED CONFIG)
find_package(meshoptimizer REQUIRED CONFIG)

# Sources include rigcast headers as "rigcast/<module>/<file>.h", the same path they are
# installed under; in the build tree that prefix is a link to the source tree.
set(RIGCAST_INCLUDE_ROOT "${PROJECT_BINARY_DIR}/include")
file(MAKE_DIRECTORY "${RIGCAST_INCLUDE_ROOT}")
if(NOT EXISTS "${RIGCAST_INCLUDE_ROOT}/rigcast")
  file(CREATE_LINK "${PROJECT_SOURCE_DIR}" "${RIGCAST_INCLUDE_ROOT}/rigcast" SYMBOLIC)
endif()

add_library(rigcast_warnings INTERFACE)
# -Wno-restrict: GCC 12 reports false positives inside std::string concatenation (GCC PR105329).
target_compile_options(rigcast_warnings INTERFACE -Wall -Wextra -Wpedantic
                       $<$<CXX_COMPILER_ID:GNU>:-Wno-restrict>
                       $<$<BOOL:${RIGCAST_WERROR}>:-Werror>)

if(RIGCAST_FUZZ)
  if(NOT CMAKE_CXX_COMPILER_ID STREQUAL "Clang")
    message(FATAL_ERROR "RIGCAST_FUZZ needs clang: -DCMAKE_CXX_COMPILER=clang++")
  endif()
  add_compile_options(-fsanitize=fuzzer-no-link,address,undefined -fno-omit-frame-pointer
                      -fno-sanitize-recover=undefined)
  add_link_options(-fsanitize=address,undefined)
endif()
if(RIGCAST_SANITIZE)
  add_compile_options(-fsanitize=address,undefined -fno-omit-frame-pointer
                      -fno-sanitize-recover=undefined)
  add_link_options(-fsanitize=address,undefined)
endif()

# rigcast_module(NAME DEPS... [INTERNAL headers...]): one library per source folder (its
# subfolders included), exported as rigcast::NAME. Its headers are installed under
# include/rigcast/NAME/, except the INTERNAL ones: kernels, bindings and parser helpers that only
# the folder's own sources, the tests, benchmarks and fuzzers include. The arrows between the
# folders are the README's "How the code is organised"; tests/layout_check.py holds the includes
# to them.
function(rigcast_module name)
  cmake_parse_arguments(PARSE_ARGV 1 arg "" "" "INTERNAL")
  file(GLOB_RECURSE srcs CONFIGURE_DEPENDS "${PROJECT_SOURCE_DIR}/${name}/*.cpp")
  file(GLOB_RECURSE hdrs CONFIGURE_DEPENDS RELATIVE "${PROJECT_SOURCE_DIR}/${name}"
       "${PROJECT_SOURCE_DIR}/${name}/*.h")
  add_library(rigcast_${name} ${srcs})
  target_link_libraries(rigcast_${name} PRIVATE $<BUILD_INTERFACE:rigcast_warnings>)
  set_target_properties(rigcast_${name} PROPERTIES POSITION_INDEPENDENT_CODE ON
                        EXPORT_NAME ${name})
  add_library(rigcast::${name} ALIAS rigcast_${name})
  target_include_directories(rigcast_${name} PUBLIC
    $<BUILD_INTERFACE:${RIGCAST_INCLUDE_ROOT}>
    $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)
  target_link_libraries(rigcast_${name} PUBLIC ${arg_UNPARSED_ARGUMENTS})
  foreach(h IN LISTS hdrs)
    if(NOT h IN_LIST arg_INTERNAL)
      get_filename_component(sub "${h}" DIRECTORY)
      install(FILES "${name}/${h}" DESTINATION ${CMAKE_INSTALL_INCLUDEDIR}/rigcast/${name}/${sub})
    endif()
  endforeach()
  set_property(GLOBAL APPEND PROPERTY RIGCAST_MODULES rigcast_${name})
endfunction()

# core: errors as values, bounded byte ranges, atomic files, units.
rigcast_module(core Eigen3::Eigen INTERNAL huge_pages.h)
# take: marker takes, every take format, stabilisation.
rigcast_module(take rigcast::core INTERNAL c3d_parameters.h text_lines.h)
target_link_libraries(rigcast_take PRIVATE TBB::tbb)
# rig: characters, every character format (glTF/GLB incl. gltfpack output, Assimp formats, OBJ
# folders), animated glTF out.
rigcast_module(rig rigcast::core nlohmann_json::nlohmann_json
               INTERNAL character_source.h gltf_accessors.h gltf_container.h gltf_meshopt.h)
target_link_libraries(rigcast_rig PRIVATE TinyGLTF::TinyGLTF assimp::assimp OpenMeshCore
                      meshoptimizer::meshoptimizer)
# media: images, PNG, video through ffmpeg, SVG charts, the software rasteriser.
rigcast_module(media rigcast::core)
# pca: the paper's features: scatter, basis, projection, evaluation, k-bins, parameter files.
rigcast_module(pca rigcast::take nlohmann_json::nlohmann_json)
target_link_libraries(rigcast_pca PRIVATE TBB::tbb)
# retarget: correspondence maps, RBF warp, the pipeline, rig solvers (solvers/) and their
# numerics (solve/).
rigcast_module(retarget rigcast::rig rigcast::take nlohmann_json::nlohmann_json
               INTERNAL solvers/rig_bindings.h solve/clip_pcg.h solve/spd_sweep.h
                        solve/clip_frames.h solve/clip_solver.h solve/banded_clip.h)
# perception: the paper's perceptual test: plans, votes, Wilcoxon tests.
rigcast_module(perception rigcast::pca rigcast::media nlohmann_json::nlohmann_json)
# app: what each subcommand does with files (convert, evaluate + reports, map init, retarget,
# batch, perception render); the CLI parses flags into its options structs.
rigcast_module(app rigcast::retarget rigcast::perception rigcast::pca rigcast::media
               rigcast::rig rigcast::take nlohmann_json::nlohmann_json INTERNAL batch_run.h)
target_link_libraries(rigcast_app PRIVATE TBB::tbb)
# Batch outputs record the version that made them: a new rigcast redoes them (app/batch.cpp).
target_compile_definitions(rigcast_app PRIVATE RIGCAST_VERSION="${PROJECT_VERSION}")
# GCC's -O2 vectorises only loops whose trip count is a known multiple of the vector width; the
# small dense kernels' short loops of run-time length need the dynamic cost model. It reorders
# no floating-point arithmetic (that would take -ffast-math).
set(solve retarget/solve)
if(CMAKE_CXX_COMPILER_ID STREQUAL "GNU")
  set_source_files_properties(${solve}/spd_sweep.cpp ${solve}/spd_sweep_avx2.cpp
                              ${solve}/clip_pcg.cpp ${solve}/clip_pcg_avx2.cpp
                              ${solve}/clip_pcg_avx512.cpp
                              ${solve}/bounded_lsq.cpp PROPERTIES
                              COMPILE_OPTIONS "-fvect-cost-model=dynamic")
endif()
# The sweep (the banded clip solve's kernel) and the clip PCG have second builds for AVX2 (the
# PCG a third for AVX-512, no FMA), chosen at run time (retarget/solve/spd_sweep.cpp,
# retarget/solve/clip_pcg.cpp): bitwise the same results, wider loops.
if(CMAKE_SYSTEM_PROCESSOR MATCHES "x86_64|AMD64" AND CMAKE_CXX_COMPILER_ID MATCHES "GNU|Clang")
  set_property(SOURCE ${solve}/spd_sweep_avx2.cpp ${solve}/clip_pcg_avx2.cpp APPEND PROPERTY
               COMPILE_OPTIONS "-mavx2")
  # AVX-512F has FMA instructions of its own: no contraction, or the sums would round differently.
  set_property(SOURCE ${solve}/clip_pcg_avx512.cpp APPEND PROPERTY COMPILE_OPTIONS "-mavx512f"
               "-ffp-contract=off")
  target_compile_definitions(rigcast_retarget PRIVATE RIGCAST_SPD_SWEEP_AVX2=1
                             RIGCAST_CLIP_PCG_AVX2=1)
endif()

add_subdirectory(cli)
add_subdirectory(blender)

get_property(rigcast_modules GLOBAL PROPERTY RIGCAST_MODULES)
install(TARGETS ${rigcast_modules} EXPORT rigcastTargets
        ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR}
        LIBRARY DESTINATION ${CMAKE_INSTALL_LIBDIR})
install(EXPORT rigcastTargets NAMESPACE rigcast::
        DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/rigcast)
include(CMakePackageConfigHelpers)
configure_package_config_file(cmake/rigcastConfig.cmake.in
  "${PROJECT_BINARY_DIR}/rigcastConfig.cmake"
  INSTALL_DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/rigcast)
write_basic_package_version_file("${PROJECT_BINARY_DIR}/rigcastConfigVersion.cmake"
  COMPATIBILITY SameMinorVersion)
install(FILES "${PROJECT_BINARY_DIR}/rigcastConfig.cmake"
              "${PROJECT_BINARY_DIR}/rigcastConfigVersion.cmake"
        DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/rigcast)

if(RIGCAST_BUILD_TESTS)
  enable_testing()
  add_subdirectory(tests)
endif()
if(RIGCAST_BUILD_BENCH)
  add_subdirectory(bench)
endif()
if(RIGCAST_FUZZ)
  add_subdirectory(fuzz)
endif()
