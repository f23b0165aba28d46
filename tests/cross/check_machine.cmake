# Every file in FILES ('|'-separated) is an ELF of class CLASS for MACHINE
# (readelf -h): the cross build produced target code and linked target
# libraries (CMake only resolves the symlink of the .so for us).
string(REPLACE "|" ";" files "${FILES}")
foreach(f IN LISTS files)
  get_filename_component(real "${f}" REALPATH)
  execute_process(COMMAND readelf -h "${real}" RESULT_VARIABLE rc OUTPUT_VARIABLE out ERROR_VARIABLE err)
  if(NOT rc EQUAL 0)
    message(FATAL_ERROR "readelf -h ${real} failed: ${err}")
  endif()
  if(NOT out MATCHES "Class:[ \t]+${CLASS}\n" OR NOT out MATCHES "Machine:[ \t]+${MACHINE}\n")
    message(FATAL_ERROR "${real} is not ${CLASS} ${MACHINE}:\n${out}")
  endif()
  message(STATUS "${real}: ${CLASS} ${MACHINE}")
endforeach()
