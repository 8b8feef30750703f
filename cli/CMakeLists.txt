file(GLOB cli_srcs CONFIGURE_DEPENDS "${CMAKE_CURRENT_SOURCE_DIR}/*.cpp")
add_executable(rigcast ${cli_srcs})
target_link_libraries(rigcast PRIVATE rigcast::app
                      CLI11::CLI11 nlohmann_json::nlohmann_json rigcast_warnings)
target_compile_definitions(rigcast PRIVATE RIGCAST_VERSION="${PROJECT_VERSION}")
install(TARGETS rigcast RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
