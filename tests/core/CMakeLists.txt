# Unit tests of core/, one file per module, plus the allocation test (its own
# binary against the EIGEN_RUNTIME_NO_MALLOC build of the core, with counting
# global operator new/delete) and the determinism / replay test.

if(NOT TARGET qfusion_test_support)
  add_subdirectory(${CMAKE_CURRENT_SOURCE_DIR}/../support ${CMAKE_CURRENT_BINARY_DIR}/support)
endif()

qfusion_add_test(qfusion_core_tests
  SOURCES
    test_dmath.cpp
    test_atom_model.cpp
    test_fringe_resolver.cpp
    test_classical_window.cpp
    test_window_rate.cpp
    test_window_smoother.cpp
    test_phase_diversity.cpp
    test_engine_rate.cpp
    test_bias_filter.cpp
    test_nav1d.cpp
    test_nav_reset.cpp
    test_config.cpp
    test_classical_checks.cpp
    test_shot_matcher.cpp
    test_channel_combiner.cpp
    test_fringe_reacquisition.cpp
    test_names.cpp
    test_engine_shots.cpp
    test_engine_classical.cpp
    test_engine_consistency.cpp
    test_engine_estimation.cpp
    test_engine_output_blend.cpp
    test_engine_dual.cpp
    test_determinism.cpp
    test_checkpoint.cpp
    test_checkpoint_resume.cpp
    test_fuzz_regressions.cpp
    test_health.cpp
  LIBS qfusion::core qfusion_test_support
  LABELS core)

# Counting allocator replaces the global operator new/delete for the whole
# executable, so it is compiled into this binary only.
qfusion_add_test(qfusion_alloc_tests
  SOURCES
    test_alloc.cpp
    ${CMAKE_CURRENT_SOURCE_DIR}/../support/counting_allocator.cpp
  LIBS qfusion_core_nomalloc qfusion_test_support
  LABELS core alloc)

# The checkpoint code's allocation test (own binary, same reason).
qfusion_add_test(qfusion_checkpoint_alloc_tests
  SOURCES
    test_checkpoint_alloc.cpp
    ${CMAKE_CURRENT_SOURCE_DIR}/../support/counting_allocator.cpp
  LIBS qfusion_core_nomalloc qfusion_test_support
  LABELS core alloc checkpoint)
