# Benchmarks print speed as ratios against a reference measured in the same run; they assert
# nothing about time. Run: build/bench/bench_read_c3d
file(GLOB benches CONFIGURE_DEPENDS "${CMAKE_CURRENT_SOURCE_DIR}/bench_*.cpp")
foreach(src ${benches})
  get_filename_component(name ${src} NAME_WE)
  add_executable(${name} ${src})
  target_link_libraries(${name} PRIVATE rigcast::app rigcast_warnings)
  # bench_pca_evaluate runs bench/pca_evaluate_numpy.py from the source tree.
  target_compile_definitions(${name} PRIVATE RIGCAST_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
  # bench_transfer shares its ground truth with the tests (tests/transfer_eval.h).
  target_include_directories(${name} PRIVATE "${PROJECT_SOURCE_DIR}/tests")
endforeach()
