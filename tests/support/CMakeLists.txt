# Shared test helpers. Depends on the HAL only (header-only), so the same
# library links into tests built against qfusion::core and against the
# qfusion_core_nomalloc variant without duplicating the core.
add_library(qfusion_test_support STATIC event_gen.cpp fault_script.cpp)
target_include_directories(qfusion_test_support PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(qfusion_test_support PUBLIC qfusion::hal PRIVATE qfusion::warnings)
