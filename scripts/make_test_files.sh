#!/usr/bin/env bash
# Regenerates the golden files of tests/data/ (with tests/data/expected.txt) and the
# seed corpus of fuzz/corpus/ with tests/make_test_files.c.  The outputs are
# committed: run this only when a new golden file is added on purpose, never to make
# a failing golden test pass (see docs/robustness.md).  Crashers found by the fuzzers
# are added to fuzz/corpus/<target>/ by hand, not by this script.
#   scripts/make_test_files.sh [BUILD_DIR]   (default build/, configured by bootstrap)
set -euo pipefail
cd "$(dirname "$0")/.."
build=${1:-build}
[ -f "$build/CMakeCache.txt" ] || cmake -S . -B "$build" -G Ninja -DCMAKE_BUILD_TYPE=Release
cmake --build "$build" --target make_test_files -j2
mkdir -p tests/data fuzz/corpus/decode fuzz/corpus/random_access fuzz/corpus/roundtrip
rm -f tests/data/*.stm fuzz/corpus/*/seed-*
"$build/tests/make_test_files" tests/data fuzz/corpus
ls -l tests/data fuzz/corpus/*
