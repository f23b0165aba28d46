#!/bin/sh
# The sim model library (what a backend links) holds no studies code, starts
# no threads and throws nothing. Usage: model_symbols.sh NM MODEL.a STUDIES.a
#
# 1. No strong qfusion:: symbol that the studies library defines is defined
#    or referenced in the model archive (studies code copied or called).
# 2. No symbol of the model archive names the studies' entry points (studies
#    code moved into the model), std::thread or pthread_create, or the
#    exception runtime (__cxa_throw, __cxa_begin_catch, __cxa_rethrow).
#    Library calls such as std::__throw_length_error are allowed: they end
#    the program when reached from code built with -fno-exceptions.
set -eu
nm=$1
model=$2
studies=$3
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT

"$nm" -C "$model" > "$tmp/model.nm"
"$nm" -C --defined-only "$studies" > "$tmp/studies.nm"
# "ADDR T name" (defined) or "         U name" (referenced): the name.
sed -n 's/^[0-9a-fA-F ]* [A-Za-z] //p' "$tmp/model.nm" | sort -u > "$tmp/model.syms"
sed -n 's/^[0-9a-fA-F]* [TDBR] //p' "$tmp/studies.nm" | grep '^qfusion::' | sort -u > "$tmp/studies.syms"
if [ ! -s "$tmp/model.syms" ] || [ ! -s "$tmp/studies.syms" ]; then
  echo "no symbols read from $model or $studies (nm: $nm)"
  exit 1
fi

fail=0
comm -12 "$tmp/model.syms" "$tmp/studies.syms" > "$tmp/shared"
if [ -s "$tmp/shared" ]; then
  echo "the model library defines or uses symbols of the studies library:"
  cat "$tmp/shared"
  fail=1
fi
forbidden='qfusion::sim::[A-Za-z_:]*([Cc]ampaign|[Ss]tud(y|ies)|[Aa]llan|[Pp]ropagator|run_scenario|run_faulted|run_draw_study|DrawStudy)|std::thread|pthread_create|__cxa_throw|__cxa_begin_catch|__cxa_rethrow'
if grep -E "$forbidden" "$tmp/model.syms" > "$tmp/bad"; then
  echo "the model library holds studies, thread or exception symbols:"
  cat "$tmp/bad"
  fail=1
fi
if [ "$fail" -ne 0 ]; then exit 1; fi
echo "model: $(wc -l < "$tmp/model.syms") symbols, none from the studies ($(wc -l < "$tmp/studies.syms")), threads or throw"
