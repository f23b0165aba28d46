# The fusion core: Eigen only, no I/O, no exceptions, no allocation after
# construction. -ffp-contract=off and scalar Eigen keep x86-64 and ARM builds
# bit-identical (no fused multiply-add, no ISA-specific vector reductions).
set(QFUSION_CORE_SOURCES
  src/dmath.cpp
  src/atom_model.cpp
  src/fringe_resolver.cpp
  src/classical_window.cpp
  src/classical_window_cubic.cpp
  src/dynamics_estimate.cpp
  src/window_smoother.cpp
  src/prior_error.cpp
  src/fringe_tracker.cpp
  src/phase_diversity.cpp
  src/bias_filter.cpp
  src/nav1d.cpp
  src/config.cpp
  src/counters.cpp
  src/classical_checks.cpp
  src/shot_matcher.cpp
  src/channel_combiner.cpp
  src/fringe_reacquisition.cpp
  src/engine.cpp
  src/engine_update.cpp
  src/engine_output.cpp
  src/engine_classical.cpp
  src/engine_checkpoint.cpp
  src/engine_prior.cpp
  src/checkpoint.cpp
  src/checkpoint_values.cpp
)

function(qfusion_core_library target)
  add_library(${target} STATIC ${QFUSION_CORE_SOURCES})
  target_include_directories(${target} PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
  target_link_libraries(${target} PUBLIC qfusion::hal Eigen3::Eigen PRIVATE qfusion::warnings)
  target_compile_definitions(${target} PUBLIC EIGEN_DONT_VECTORIZE EIGEN_MPL2_ONLY)
  # -fno-semantic-interposition: the core is position independent, and
  # without it GCC may not inline one of its own public functions into
  # another (a shared object's caller could interpose it); nothing does, and
  # the engine's per-sample steps are such small public methods.
  target_compile_options(${target} PRIVATE -ffp-contract=off -fno-exceptions -fno-rtti
                         -fno-math-errno -fno-semantic-interposition)
  set_target_properties(${target} PROPERTIES POSITION_INDEPENDENT_CODE ON)
endfunction()

qfusion_core_library(qfusion_core)
add_library(qfusion::core ALIAS qfusion_core)

# The same core with Eigen's run-time malloc check compiled in, for the
# steady-state allocation test (the define changes Eigen's inline code, so it
# must be a separate build of the sources, not a flag on the test alone).
if(QFUSION_BUILD_TESTS)
  qfusion_core_library(qfusion_core_nomalloc)
  target_compile_definitions(qfusion_core_nomalloc PUBLIC EIGEN_RUNTIME_NO_MALLOC)
  # eigen_assert (the check's carrier) routed to a test handler before any
  # Eigen header, here and in the tests that link this: on even with -DNDEBUG.
  set(_qf_eigen_check ${PROJECT_SOURCE_DIR}/tests/support/eigen_check)
  target_sources(qfusion_core_nomalloc PRIVATE ${_qf_eigen_check}.cpp)
  target_compile_options(qfusion_core_nomalloc PUBLIC "SHELL:-include ${_qf_eigen_check}.hpp")
endif()
