#!/usr/bin/env bash
# Installs the build into a scratch prefix, then configures, builds and runs a consumer project that
# uses find_package(libwake): the exported CMake package works for a user. The consumer must exit 0
# and print the farm power PyWake gives for its case, within the relative tolerance.
set -euo pipefail
build_dir="$1"; source_dir="$2"; work="$3"; sanitize="$4"; expected_farm_power_w="$5"; rtol="$6"
flags=()
# A sanitizer build of libwake needs a sanitizer-built consumer (the ASan runtime must come first).
[ "$sanitize" = ON ] && flags=(-DCMAKE_C_FLAGS=-fsanitize=address,undefined -DCMAKE_EXE_LINKER_FLAGS=-fsanitize=address,undefined)
rm -rf "$work"
cmake --install "$build_dir" --prefix "$work/prefix" >/dev/null
test -f "$work/prefix/include/libwake/libwake.h"
cmake -S "$source_dir/consumer" -B "$work/consumer-build" -G Ninja -DCMAKE_PREFIX_PATH="$work/prefix" "${flags[@]}" >/dev/null
cmake --build "$work/consumer-build" >/dev/null
# set -e: a consumer that exits non-zero fails the check here.
output="$(LD_LIBRARY_PATH="$work/prefix/lib:$work/prefix/lib64:${LD_LIBRARY_PATH:-}" "$work/consumer-build/consumer")"
echo "$output"
farm_power_w="$(sed -n 's/^farm_power_w \([-+0-9.eE]*\)$/\1/p' <<<"$output")"
[ -n "$farm_power_w" ] || { echo "check_install: no 'farm_power_w VALUE' line in the consumer's output" >&2; exit 1; }
awk -v got="$farm_power_w" -v want="$expected_farm_power_w" -v rtol="$rtol" 'BEGIN {
  err = (got - want) / want; if (err < 0) err = -err
  if (err <= rtol) { printf "farm power within %.1e of %s W (relative error %.2e)\n", rtol, want, err; exit 0 }
  printf "check_install: farm_power_w %s differs from the expected %s W by %.2e relative (tolerance %.1e)\n", got, want, err, rtol > "/dev/stderr"
  exit 1 }'
