find_package(GTest REQUIRED CONFIG)
include(GoogleTest)

# One test executable per module folder (tests/io, tests/pca, ...), mirroring the source tree.
foreach(module io pca retarget cli)
  file(GLOB srcs CONFIGURE_DEPENDS "${CMAKE_CURRENT_SOURCE_DIR}/${module}/*.cpp")
  if(NOT srcs)
    continue()
  endif()
  add_executable(rigcast_${module}_tests ${srcs})
  target_include_directories(rigcast_${module}_tests PRIVATE "${CMAKE_CURRENT_SOURCE_DIR}")
  target_link_libraries(rigcast_${module}_tests PRIVATE rigcast::retarget rigcast::pca rigcast::io
                        GTest::gtest_main nlohmann_json::nlohmann_json rigcast_warnings)
  target_compile_definitions(rigcast_${module}_tests PRIVATE
    RIGCAST_SHARED_DATA_DEFAULT="${RIGCAST_SHARED_DATA}"
    RIGCAST_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
    RIGCAST_EXE="$<TARGET_FILE:rigcast>"
    RIGCAST_VERSION_STRING="${PROJECT_VERSION}"
    RIGCAST_TOOLS_DIR="${PROJECT_BINARY_DIR}/tools")
  if(module STREQUAL "retarget" OR module STREQUAL "io")
    target_link_libraries(rigcast_${module}_tests PRIVATE TinyGLTF::TinyGLTF assimp::assimp)
  endif()
  add_dependencies(rigcast_${module}_tests rigcast)
  gtest_discover_tests(rigcast_${module}_tests DISCOVERY_TIMEOUT 60
                       PROPERTIES TIMEOUT 600)
endforeach()

# find_package(rigcast) from a program outside the tree, against a fresh install.
add_test(NAME install_and_consume
         COMMAND ${CMAKE_COMMAND} -DBUILD_DIR=${PROJECT_BINARY_DIR}
                 -DCONSUMER_DIR=${CMAKE_CURRENT_SOURCE_DIR}/consumer
                 -DWORK_DIR=${CMAKE_CURRENT_BINARY_DIR}/consumer_work
                 -P ${CMAKE_CURRENT_SOURCE_DIR}/consumer/run.cmake)
set_tests_properties(install_and_consume PROPERTIES TIMEOUT 600)

# The house style is clang-format's (.clang-format, Google base): every C++ file must match it.
find_program(CLANG_FORMAT clang-format)
if(CLANG_FORMAT)
  add_test(NAME clang_format
           COMMAND sh -c "find io pca retarget cli tests bench fuzz -name '*.cpp' -o -name '*.h' | xargs '${CLANG_FORMAT}' --dry-run -Werror"
           WORKING_DIRECTORY ${PROJECT_SOURCE_DIR})
endif()

# The Blender add-on, installed from its zip into headless Blender (tests/blender/*_test.py);
# skipped with a message when Blender is missing, failed when it is missing under CI.
foreach(t take_import map_editor result_import retarget_failure)
  add_test(NAME blender_addon_${t}
           COMMAND sh ${CMAKE_CURRENT_SOURCE_DIR}/blender/run_blender.sh
                   ${CMAKE_CURRENT_SOURCE_DIR}/blender/${t}_test.py
                   --zip ${RIGCAST_BLENDER_ZIP} --rigcast $<TARGET_FILE:rigcast>
                   --source ${PROJECT_SOURCE_DIR})
  set_tests_properties(blender_addon_${t} PROPERTIES SKIP_RETURN_CODE 77 TIMEOUT 300)
endforeach()
