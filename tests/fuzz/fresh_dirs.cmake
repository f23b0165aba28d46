# cmake -DSCRATCH=dir -DARTIFACTS=dir -P fresh_dirs.cmake: empties (recreates)
# the scratch corpus and the artifact directory of one fuzz target.
foreach(d IN ITEMS "${SCRATCH}" "${ARTIFACTS}")
  if(d STREQUAL "")
    message(FATAL_ERROR "fresh_dirs.cmake: SCRATCH and ARTIFACTS must be set")
  endif()
  file(REMOVE_RECURSE "${d}")
  file(MAKE_DIRECTORY "${d}")
endforeach()
