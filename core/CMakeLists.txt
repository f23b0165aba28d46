# The fusion core: Eigen only, no I/O, no exceptions, no allocation after
# construction. -ffp-contract=off and scalar Eigen keep x86-64 and ARM builds
# bit-identical (no fused multiply-add, no ISA-specific vector reductions).
add_library(qfusion_core STATIC
  src/dmath.cpp
  src/atom_model.cpp
  src/fringe_resolver.cpp
  src/classical_window.cpp
  src/bias_filter.cpp
  src/nav1d.cpp
  src/config.cpp
  src/counters.cpp
  src/engine.cpp
)
add_library(qfusion::core ALIAS qfusion_core)
target_include_directories(qfusion_core PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(qfusion_core PUBLIC qfusion::hal Eigen3::Eigen PRIVATE qfusion::warnings)
target_compile_definitions(qfusion_core PUBLIC EIGEN_DONT_VECTORIZE EIGEN_MPL2_ONLY)
target_compile_options(qfusion_core PRIVATE -ffp-contract=off -fno-exceptions -fno-rtti
                       -fno-math-errno)
set_target_properties(qfusion_core PROPERTIES POSITION_INDEPENDENT_CODE ON)
