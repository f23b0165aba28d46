#!/bin/sh
# The covariance propagator is an independent check of the filter
# (covariance_propagator.hpp): its object file in the studies archive calls
# no qfusion::core code but the deterministic math (core::dm) and holds no
# Eigen code (the filter's matrices). Usage: propagator_symbols.sh NM STUDIES.a
set -eu
nm=$1
studies=$2
member=covariance_propagator.cpp.o
# "ARCHIVE:MEMBER:ADDR T name" lines of our member, then the names.
syms=$("$nm" -C -A "$studies" | sed -n "s/^.*:$member: *[0-9a-fA-F]* [A-Za-z] //p")
if [ -z "$syms" ]; then
  echo "no $member in $studies"
  exit 1
fi
# A function's own qualified name is what comes before its '(' (a parameter
# of type core::EngineConfig is fine: that is the configuration).
bad=$(printf '%s\n' "$syms" | sed 's/(.*//' | grep -E 'qfusion::core::|Eigen::' | grep -v 'qfusion::core::dm::' || true)
if [ -n "$bad" ]; then
  echo "the covariance propagator uses the filter's code (it must re-derive the model itself):"
  printf '%s\n' "$bad"
  exit 1
fi
echo "$member: $(printf '%s\n' "$syms" | wc -l) symbols, none from qfusion::core but core::dm, no Eigen"
