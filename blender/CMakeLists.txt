# The Blender add-on as an installable zip: build/blender/rigcast_blender.zip holds
# rigcast_blender/*.py and the 4.2+ extension manifest (Edit > Preferences > Add-ons >
# Install...).
file(GLOB addon_sources CONFIGURE_DEPENDS
     RELATIVE "${CMAKE_CURRENT_SOURCE_DIR}" "${CMAKE_CURRENT_SOURCE_DIR}/rigcast_blender/*.py"
     "${CMAKE_CURRENT_SOURCE_DIR}/rigcast_blender/blender_manifest.toml")
set(RIGCAST_BLENDER_ZIP "${CMAKE_CURRENT_BINARY_DIR}/rigcast_blender.zip"
    CACHE INTERNAL "The Blender add-on zip")
add_custom_command(
  OUTPUT "${RIGCAST_BLENDER_ZIP}"
  COMMAND ${CMAKE_COMMAND} -E rm -f "${RIGCAST_BLENDER_ZIP}"
  COMMAND ${CMAKE_COMMAND} -E tar cf "${RIGCAST_BLENDER_ZIP}" --format=zip ${addon_sources}
  WORKING_DIRECTORY "${CMAKE_CURRENT_SOURCE_DIR}"
  DEPENDS ${addon_sources}
  COMMENT "Packing the Blender add-on (rigcast_blender.zip)"
  VERBATIM)
add_custom_target(rigcast_blender_zip ALL DEPENDS "${RIGCAST_BLENDER_ZIP}")
