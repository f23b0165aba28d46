# The HAL is header-only: event types and the small backend interfaces.
add_library(qfusion_hal INTERFACE)
target_include_directories(qfusion_hal INTERFACE ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_compile_features(qfusion_hal INTERFACE cxx_std_20)
add_library(qfusion::hal ALIAS qfusion_hal)
