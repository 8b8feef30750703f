# cmake -DRIGCAST=EXE -DOUT=FILE -P write_schema.cmake: writes what `EXE map schema --json`
# prints to FILE (through FILE.tmp and a rename: a failed run leaves no FILE behind).
get_filename_component(dir "${OUT}" DIRECTORY)
file(MAKE_DIRECTORY "${dir}")
execute_process(COMMAND "${RIGCAST}" map schema --json
                OUTPUT_FILE "${OUT}.tmp" ERROR_VARIABLE err RESULT_VARIABLE rc)
if(NOT rc EQUAL 0)
  file(REMOVE "${OUT}.tmp" "${OUT}")
  message(FATAL_ERROR "${RIGCAST} map schema --json failed (${rc}): ${err}")
endif()
file(RENAME "${OUT}.tmp" "${OUT}")
