find_package(GTest REQUIRED CONFIG)
include(GoogleTest)

# Every glTF a test writes is kept (tests/test_util.h, tests/blender/addon_test_util.py) for the
# three.js test, which runs after them as the fixture's cleanup and plays them all.
set(RIGCAST_KEPT_GLTF ${CMAKE_CURRENT_BINARY_DIR}/kept_gltf)
set(keep_gltf FIXTURES_REQUIRED kept_gltf ENVIRONMENT RIGCAST_KEEP_GLTF=${RIGCAST_KEPT_GLTF})
add_test(NAME kept_gltf_cleared COMMAND ${CMAKE_COMMAND} -E rm -rf ${RIGCAST_KEPT_GLTF})
set_tests_properties(kept_gltf_cleared PROPERTIES FIXTURES_SETUP kept_gltf)

# One test executable per library folder (tests/take, tests/rig, ...), mirroring the source tree;
# tests/cli runs the executable.
foreach(module core take rig media pca retarget perception app cli)
  file(GLOB srcs CONFIGURE_DEPENDS "${CMAKE_CURRENT_SOURCE_DIR}/${module}/*.cpp")
  if(NOT srcs)
    continue()
  endif()
  add_executable(rigcast_${module}_tests ${srcs})
  if(RIGCAST_SANITIZE)
    # The suite is there to check rigcast's code (libraries and CLI: -O2, address + undefined);
    # the tests' own code is built at -O1 with address only, which keeps the sanitized build
    # within the CI budget.
    target_compile_options(rigcast_${module}_tests PRIVATE -O1 -fno-sanitize=undefined)
  endif()
  target_include_directories(rigcast_${module}_tests PRIVATE "${CMAKE_CURRENT_SOURCE_DIR}")
  target_link_libraries(rigcast_${module}_tests PRIVATE rigcast::app
                        GTest::gtest_main nlohmann_json::nlohmann_json rigcast_warnings)
  target_compile_definitions(rigcast_${module}_tests PRIVATE
    RIGCAST_SHARED_DATA_DEFAULT="${RIGCAST_SHARED_DATA}"
    RIGCAST_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
    RIGCAST_EXE="$<TARGET_FILE:rigcast>"
    RIGCAST_VERSION_STRING="${PROJECT_VERSION}"
    RIGCAST_TOOLS_DIR="${RIGCAST_TOOLS_DIR}")
  if(module MATCHES "^(retarget|rig|app)$")
    target_link_libraries(rigcast_${module}_tests PRIVATE TinyGLTF::TinyGLTF assimp::assimp)
  endif()
  add_dependencies(rigcast_${module}_tests rigcast)
  gtest_discover_tests(rigcast_${module}_tests DISCOVERY_TIMEOUT 60
                       PROPERTIES TIMEOUT 600 ${keep_gltf})
endforeach()

# find_package(rigcast) from a program outside the tree, against a fresh install. A sanitized
# rigcast needs a sanitized program.
if(RIGCAST_SANITIZE)
  set(consumer_flags "-fsanitize=address,undefined")
endif()
add_test(NAME install_and_consume
         COMMAND ${CMAKE_COMMAND} -DBUILD_DIR=${PROJECT_BINARY_DIR}
                 "-DCONSUMER_FLAGS=${consumer_flags}"
                 -DCONSUMER_DIR=${CMAKE_CURRENT_SOURCE_DIR}/consumer
                 -DWORK_DIR=${CMAKE_CURRENT_BINARY_DIR}/consumer_work
                 -P ${CMAKE_CURRENT_SOURCE_DIR}/consumer/run.cmake)
set_tests_properties(install_and_consume PROPERTIES TIMEOUT 600)

# With RIGCAST_SANITIZE, proof that the sanitizers are on: each canary must be reported.
if(RIGCAST_SANITIZE)
  add_executable(sanitizer_canary sanitizer_canary.cpp)
  add_test(NAME sanitizer_reports_heap_overflow COMMAND sanitizer_canary heap)
  set_tests_properties(sanitizer_reports_heap_overflow PROPERTIES
                       PASS_REGULAR_EXPRESSION "AddressSanitizer: heap-buffer-overflow")
  add_test(NAME sanitizer_reports_undefined_behaviour COMMAND sanitizer_canary ub)
  set_tests_properties(sanitizer_reports_undefined_behaviour PROPERTIES
                       PASS_REGULAR_EXPRESSION "runtime error: signed integer overflow")
endif()

# The house style is clang-format's (.clang-format, Google base): every C++ file must match it.
find_program(CLANG_FORMAT clang-format)
if(CLANG_FORMAT)
  add_test(NAME clang_format
           COMMAND sh -c "find core take rig media pca retarget perception app cli tests bench fuzz -name '*.cpp' -o -name '*.h' | xargs '${CLANG_FORMAT}' --dry-run -Werror"
           WORKING_DIRECTORY ${PROJECT_SOURCE_DIR})
endif()

# The Blender add-on, installed from its zip into headless Blender (tests/blender/*_test.py);
# skipped with a message when Blender is missing, failed when it is missing under CI.
foreach(t take_import map_editor result_import retarget_failure schema stock_import drive_scene)
  add_test(NAME blender_addon_${t}
           COMMAND sh ${CMAKE_CURRENT_SOURCE_DIR}/blender/run_blender.sh
                   ${CMAKE_CURRENT_SOURCE_DIR}/blender/${t}_test.py
                   --zip ${RIGCAST_BLENDER_ZIP} --rigcast $<TARGET_FILE:rigcast>
                   --source ${PROJECT_SOURCE_DIR})
  set_tests_properties(blender_addon_${t} PROPERTIES SKIP_RETURN_CODE 77 TIMEOUT 300 ${keep_gltf})
endforeach()

# three.js (GLTFLoader, AnimationMixer) in headless Chromium plays rigcast's outputs: its own
# and, last, every glTF the other tests kept; screenshots in tests/artifacts/three. Skipped without Chromium or the npm packages, failed under CI.
add_test(NAME three_js_plays_outputs
         COMMAND sh ${CMAKE_CURRENT_SOURCE_DIR}/three/run_three.sh $<TARGET_FILE:rigcast>
                 ${PROJECT_SOURCE_DIR} ${RIGCAST_TOOLS_DIR} ${CMAKE_CURRENT_BINARY_DIR}/artifacts/three
                 ${RIGCAST_SHARED_DATA} ${RIGCAST_KEPT_GLTF})
set_tests_properties(three_js_plays_outputs PROPERTIES SKIP_RETURN_CODE 77 TIMEOUT 600
                     FIXTURES_CLEANUP kept_gltf)

# The folders' dependency arrows, installed headers that include internal ones, and flag names
# outside cli/ (README: "How the code is organised").
find_package(Python3 COMPONENTS Interpreter)
if(Python3_FOUND)
  # The README's examples: those that use only bundled files run; the others say they have
  # placeholders.
  add_test(NAME readme_examples
           COMMAND ${Python3_EXECUTABLE} ${CMAKE_CURRENT_SOURCE_DIR}/readme_examples.py
                   ${PROJECT_SOURCE_DIR}/README.md $<TARGET_FILE:rigcast>)
  add_test(NAME layout_check
           COMMAND ${Python3_EXECUTABLE} ${CMAKE_CURRENT_SOURCE_DIR}/layout_check.py
                   ${PROJECT_SOURCE_DIR})
endif()
