# libFuzzer targets, one per input parser: fuzz_<name>.cpp -> executable fuzz_<name>, seeded from
# corpus/<name>/. Run: fuzz_c3d -max_total_time=30 corpus_copy/ ../fuzz/corpus/c3d
file(GLOB fuzzers CONFIGURE_DEPENDS "${CMAKE_CURRENT_SOURCE_DIR}/fuzz_*.cpp")
foreach(src ${fuzzers})
  get_filename_component(name ${src} NAME_WE)
  add_executable(${name} ${src})
  # Parsers live in io, except the votes CSV, basis JSON and parameter files (pca) and maps
  # (retarget); linking only what is needed keeps the sanitizer build short.
  if(name MATCHES "^fuzz_(map|manifest)$")
    target_link_libraries(${name} PRIVATE rigcast::retarget)
  elseif(name MATCHES "^fuzz_(votes|basis|params)$")
    target_link_libraries(${name} PRIVATE rigcast::pca)
  else()
    target_link_libraries(${name} PRIVATE rigcast::io)
  endif()
  if(name STREQUAL "fuzz_assimp_scene")
    target_link_libraries(${name} PRIVATE assimp::assimp)
  endif()
  target_link_options(${name} PRIVATE -fsanitize=fuzzer)
endforeach()
