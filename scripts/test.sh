#!/usr/bin/env bash
# The qfusion test command: installs what is missing, then configures, builds
# and runs the test suite for each preset:
#   host    GCC Release (+ the HIL tests and the package checks)
#   asan    GCC with ASan/LSan/UBSan
#   clang   Clang Release
#   aarch64 cross build for 64-bit ARM; tests run under qemu-aarch64, including
#           the bit-identical replay against the host build (so host goes first)
#   armhf   cross build for 32-bit ARMv7 hard-float, tests under qemu-arm
#   fuzz    Clang + libFuzzer + ASan/UBSan: each fuzz target for a bounded time
#           (QFUSION_FUZZ_SECONDS, default 30) plus its regression inputs
# Stops at the first preset that fails. "PRESET:build" only configures and
# builds it.
#
# The HIL tests (ctest label "hil": Debian 12's kernel under QEMU with vcan and
# gpio-sim, tests/hil, about 1-2 minutes) run once, in the host preset; the
# other presets exclude the label. QFUSION_HIL=0 leaves them out: they count
# as skipped in the final line.
#
# Nothing passes by not running: a preset fails when its ctest log has a
# Catch2 "No test cases matched" (a filter that ran nothing), and under
# CI=true every skipped test (exit 77, or left out by QFUSION_HIL=0) fails the
# run -- on a machine this script set up itself, everything can run.
#
#   scripts/test.sh                 all presets above, in that order
#   scripts/test.sh host clang      only these presets
#   scripts/test.sh host armhf:build
#
# The last line is "N passed, N failed[, N skipped]", summed over the presets
# that ran (a preset that does not configure or build counts as one failure).
set -euo pipefail

cd "$(dirname "${BASH_SOURCE[0]}")/.."
ROOT=$(pwd)

PRESETS=("$@")
if [[ ${#PRESETS[@]} -eq 0 ]]; then
  PRESETS=(host asan clang aarch64 armhf fuzz)
fi

total_passed=0
total_failed=0
total_skipped=0
summary=()
start_all=$SECONDS

now() { date +%H:%M:%S; }

finish() {
  local rc=$1
  echo
  echo "==== qfusion test summary ($((SECONDS - start_all)) s) ===="
  local line
  for line in "${summary[@]}"; do
    echo "  $line"
  done
  if [[ $total_skipped -gt 0 ]]; then
    echo "${total_passed} passed, ${total_failed} failed, ${total_skipped} skipped"
  else
    echo "${total_passed} passed, ${total_failed} failed"
  fi
  exit "$rc"
}

fail_step() {
  # $1 preset, $2 step, $3 rc
  echo >&2
  echo "test.sh: FAILED: preset '$1': $2 exited with status $3" >&2
  summary+=("$1: FAILED at $2 (exit $3)")
  total_failed=$((total_failed + 1))
  finish 1
}

echo "==== [$(now)] bootstrap ===="
if ! bash "$ROOT/scripts/bootstrap.sh" test; then
  echo "test.sh: FAILED: scripts/bootstrap.sh could not install the build dependencies" >&2
  summary+=("bootstrap: FAILED")
  total_failed=$((total_failed + 1))
  finish 1
fi

for spec in "${PRESETS[@]}"; do
  preset=${spec%%:*}
  build_only=0
  [[ "$spec" == *:build ]] && build_only=1
  t0=$SECONDS
  echo
  echo "==== [$(now)] preset $preset: configure ===="
  cmake --preset "$preset" || fail_step "$preset" configure $?
  t_conf=$((SECONDS - t0))

  echo "==== [$(now)] preset $preset: build ===="
  cmake --build --preset "$preset" || fail_step "$preset" build $?
  t_build=$((SECONDS - t0 - t_conf))
  if [[ $build_only -eq 1 ]]; then
    summary+=("$preset: built (tests not run: build only) (configure ${t_conf} s, build ${t_build} s)")
    continue
  fi

  echo "==== [$(now)] preset $preset: test ===="
  log="$ROOT/build/$preset/ctest-summary.log"
  ctest_args=()
  left_out=0
  if [[ "$preset" != host ]]; then
    ctest_args=(-LE hil)
  elif [[ "${QFUSION_HIL:-1}" == 0 ]]; then
    ctest_args=(-LE hil)
    left_out=$(ctest --preset "$preset" -N -L hil | sed -nE 's/^Total Tests: ([0-9]+)$/\1/p')
    left_out=${left_out:-0}
    echo "test.sh: ############ $left_out HIL test(s) SKIPPED (QFUSION_HIL=0) ############" >&2
  fi
  set +e
  ctest --preset "$preset" "${ctest_args[@]}" 2>&1 | tee "$log"
  rc=${PIPESTATUS[0]}
  ctest_rc=$rc
  set -e
  if grep -q '(Skipped)' "$log"; then
    echo "test.sh: ############ SKIPPED in preset $preset: $(grep '(Skipped)' "$log" | sed -E 's/^[[:space:]]*[0-9]+ - //' | tr '\n' ' ')############" >&2
  fi

  # ctest's closing line: "100% tests passed, 0 tests failed out of 57".
  line=$(grep -E '[0-9]+% tests passed, [0-9]+ tests? failed out of [0-9]+' "$log" | tail -n 1 || true)
  # ctest counts skipped tests (listed under "did not run") as not failed.
  skipped=$(awk '/The following tests did not run:/ { f = 1; next }
                 f && /^\t/ { c++; next }
                 f { f = 0 }
                 END { print c + 0 }' "$log")
  if [[ -n "$line" ]]; then
    failed=$(sed -E 's/.* ([0-9]+) tests? failed out of ([0-9]+).*/\1/' <<<"$line")
    total=$(sed -E 's/.* ([0-9]+) tests? failed out of ([0-9]+).*/\2/' <<<"$line")
    passed=$((total - failed - skipped))
  else
    passed=0
    failed=0
    skipped=0
  fi
  skipped=$((skipped + left_out))
  # A failing ctest without a countable failure (no tests found, a crash of
  # ctest itself) still counts as one.
  if [[ $rc -ne 0 && $failed -eq 0 ]]; then
    failed=1
  fi
  # A Catch2 filter that matched nothing ran no test; with -w NoTests it
  # fails, and this catches any binary registered without it.
  phantom=$(grep -c "No test cases matched" "$ROOT/build/$preset/Testing/Temporary/LastTest.log" 2>/dev/null || true)
  if [[ ${phantom:-0} -gt 0 ]]; then
    echo "test.sh: FAILED: preset '$preset': $phantom ctest(s) ran no test case (\"No test cases matched\" in Testing/Temporary/LastTest.log)" >&2
    failed=$((failed + phantom))
    rc=1
  fi
  if [[ "${CI:-}" == true && $skipped -gt 0 ]]; then
    echo "test.sh: FAILED: preset '$preset': $skipped test(s) skipped under CI=true (a machine set up by scripts/bootstrap.sh runs everything)" >&2
    failed=$((failed + skipped))
    skipped=0
    rc=1
  fi
  total_passed=$((total_passed + passed))
  total_failed=$((total_failed + failed))
  total_skipped=$((total_skipped + skipped))
  dt=$((SECONDS - t0))
  t_test=$((dt - t_conf - t_build))
  counts="$passed passed, $failed failed"
  [[ $skipped -eq 0 ]] || counts+=", $skipped skipped"
  if [[ $rc -ne 0 ]]; then
    summary+=("$preset: FAILED: $counts (${dt} s)")
    echo "test.sh: FAILED: preset '$preset': $failed failed (ctest exit status ${ctest_rc})" >&2
    finish 1
  fi
  summary+=("$preset: ok: $counts (${dt} s: configure ${t_conf}, build ${t_build}, test ${t_test})")
done

finish 0
