#!/usr/bin/env bash
# Installs the build into a temporary prefix, moves the prefix (the package must be
# relocatable), then builds the consumer with find_package(stm) and with pkg-config
# (shared and static) and runs each.
# Usage: consumer_test.sh BUILD_DIR SOURCE_DIR
set -euo pipefail
build=$1
src=$2
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
cmake --install "$build" --prefix "$work/prefix" > "$work/install.log"
mv "$work/prefix" "$work/moved"
prefix="$work/moved"

cmake -S "$src/tests/consumer" -B "$work/cmake-build" -DCMAKE_PREFIX_PATH="$prefix" \
  -DCMAKE_BUILD_TYPE=Release > "$work/cfg.log"
cmake --build "$work/cmake-build" > "$work/build.log"
LD_LIBRARY_PATH="$prefix/lib:${LD_LIBRARY_PATH:-}" "$work/cmake-build/consumer"
"$work/cmake-build/consumer_static"
# The shared consumer must really use the shared library with the major SONAME.
readelf -d "$work/cmake-build/consumer" | grep -q 'NEEDED.*libstm.so.0'

libdir=$(ls -d "$prefix"/lib*/pkgconfig | head -n1)
export PKG_CONFIG_PATH="$libdir"
cc -std=c99 -Wall -Werror $(pkg-config --cflags stm) "$src/tests/consumer/main.c" \
  -o "$work/pc-shared" $(pkg-config --libs stm)
LD_LIBRARY_PATH="$prefix/lib:${LD_LIBRARY_PATH:-}" "$work/pc-shared"
cc -std=c99 -Wall -Werror -DSTM_STATIC $(pkg-config --cflags stm) "$src/tests/consumer/main.c" \
  -o "$work/pc-static" -Wl,-Bstatic $(pkg-config --libs-only-L stm) -lstm -Wl,-Bdynamic \
  $(pkg-config --libs --static stm | sed 's/-lstm//')
"$work/pc-static"
echo "consumer builds: find_package shared+static, pkg-config shared+static: ok"
