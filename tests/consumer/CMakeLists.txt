cmake_minimum_required(VERSION 3.25)
project(rigcast_consumer LANGUAGES CXX)
set(CMAKE_CXX_STANDARD 20)
find_package(rigcast 0.1 REQUIRED CONFIG)
# Every installed header, included once: the public set compiles on its own (no internal header
# is missing from the install).
file(GLOB_RECURSE installed RELATIVE "${rigcast_DIR}/../../../include"
     "${rigcast_DIR}/../../../include/rigcast/*.h")
list(SORT installed)
set(all_headers "")
foreach(h IN LISTS installed)
  string(APPEND all_headers "#include <${h}>\n")
endforeach()
file(WRITE "${CMAKE_CURRENT_BINARY_DIR}/all_headers.cpp" "${all_headers}")
list(LENGTH installed n)
message(STATUS "consumer: ${n} installed rigcast headers")
add_executable(consumer main.cpp "${CMAKE_CURRENT_BINARY_DIR}/all_headers.cpp")
target_link_libraries(consumer PRIVATE rigcast::take rigcast::pca rigcast::retarget rigcast::app)
