# libFuzzer targets, one per input parser: fuzz_<name>.cpp -> executable fuzz_<name>, seeded from
# corpus/<name>/. Run: fuzz_c3d -max_total_time=30 corpus_copy/ ../fuzz/corpus/c3d
file(GLOB fuzzers CONFIGURE_DEPENDS "${CMAKE_CURRENT_SOURCE_DIR}/fuzz_*.cpp")
foreach(src ${fuzzers})
  get_filename_component(name ${src} NAME_WE)
  add_executable(${name} ${src})
  # Every parser fuzzed so far lives in io; linking only it keeps the sanitizer build short.
  target_link_libraries(${name} PRIVATE rigcast::io)
  target_link_options(${name} PRIVATE -fsanitize=fuzzer)
endforeach()
