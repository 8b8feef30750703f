# The Blender add-on as an installable zip: build/blender/rigcast_blender.zip holds
# rigcast_blender/*.py, the 4.2+ extension manifest and schema.json, the solvers and their
# settings as `rigcast map schema --json` prints them (Edit > Preferences > Add-ons >
# Install...). The files are staged under this binary dir and zipped from there; the source tree
# is not written to.
file(GLOB addon_sources CONFIGURE_DEPENDS
     RELATIVE "${CMAKE_CURRENT_SOURCE_DIR}" "${CMAKE_CURRENT_SOURCE_DIR}/rigcast_blender/*.py"
     "${CMAKE_CURRENT_SOURCE_DIR}/rigcast_blender/blender_manifest.toml")
set(RIGCAST_BLENDER_ZIP "${CMAKE_CURRENT_BINARY_DIR}/rigcast_blender.zip"
    CACHE INTERNAL "The Blender add-on zip")
set(stage "${CMAKE_CURRENT_BINARY_DIR}/stage")
set(staged)
foreach(f IN LISTS addon_sources)
  add_custom_command(
    OUTPUT "${stage}/${f}"
    COMMAND ${CMAKE_COMMAND} -E copy "${CMAKE_CURRENT_SOURCE_DIR}/${f}" "${stage}/${f}"
    DEPENDS "${CMAKE_CURRENT_SOURCE_DIR}/${f}"
    VERBATIM)
  list(APPEND staged "${stage}/${f}")
endforeach()
# Regenerated whenever rigcast is rebuilt (DEPENDS on the target: a file-level dependency too).
add_custom_command(
  OUTPUT "${stage}/rigcast_blender/schema.json"
  COMMAND ${CMAKE_COMMAND} "-DRIGCAST=$<TARGET_FILE:rigcast>"
          "-DOUT=${stage}/rigcast_blender/schema.json"
          -P "${CMAKE_CURRENT_SOURCE_DIR}/write_schema.cmake"
  DEPENDS rigcast "${CMAKE_CURRENT_SOURCE_DIR}/write_schema.cmake"
  COMMENT "Writing the add-on's schema.json (rigcast map schema --json)"
  VERBATIM)
list(APPEND staged "${stage}/rigcast_blender/schema.json")
set(zipped ${addon_sources} rigcast_blender/schema.json)
add_custom_command(
  OUTPUT "${RIGCAST_BLENDER_ZIP}"
  COMMAND ${CMAKE_COMMAND} -E rm -f "${RIGCAST_BLENDER_ZIP}"
  COMMAND ${CMAKE_COMMAND} -E tar cf "${RIGCAST_BLENDER_ZIP}" --format=zip ${zipped}
  WORKING_DIRECTORY "${stage}"
  DEPENDS ${staged}
  COMMENT "Packing the Blender add-on (rigcast_blender.zip)"
  VERBATIM)
add_custom_target(rigcast_blender_zip ALL DEPENDS "${RIGCAST_BLENDER_ZIP}")
