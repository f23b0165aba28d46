# Catch2 2.13 (Debian's single header) with our own main, so the same test
# binaries build for ARM and run under qemu-user.
find_package(Catch2 2.13 REQUIRED)
include(Catch)

add_library(qfusion_catch_main STATIC catch_main.cpp)
target_link_libraries(qfusion_catch_main PUBLIC Catch2::Catch2)
target_compile_definitions(qfusion_catch_main PUBLIC CATCH_CONFIG_ENABLE_BENCHMARKING)

# qfusion_add_test(NAME SOURCES... LIBS ...): one Catch2 binary, each TEST_CASE
# registered with CTest.
function(qfusion_add_test name)
  cmake_parse_arguments(ARG "" "" "SOURCES;LIBS;LABELS" ${ARGN})
  add_executable(${name} ${ARG_SOURCES})
  target_link_libraries(${name} PRIVATE qfusion_catch_main qfusion::warnings ${ARG_LIBS})
  target_include_directories(${name} PRIVATE ${CMAKE_CURRENT_FUNCTION_LIST_DIR}/support)
  # Cross builds run under qemu-user, which does not emulate every socket
  # option: cases tagged [kernel] need the real kernel (tests/hil has one).
  set(spec "")
  if(CMAKE_CROSSCOMPILING)
    set(spec TEST_SPEC "~[kernel]")
  endif()
  catch_discover_tests(${name} TEST_PREFIX "${name}:" PROPERTIES LABELS "${ARG_LABELS}"
                       DISCOVERY_TIMEOUT 60 ${spec})
endfunction()

add_subdirectory(core)
add_subdirectory(sim)
foreach(part platform hil cross package)
  if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/${part}/CMakeLists.txt)
    add_subdirectory(${part})
  endif()
endforeach()

if(QFUSION_BUILD_BENCH)
  add_subdirectory(bench)
endif()
