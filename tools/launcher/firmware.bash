# shellcheck shell=bash
# tools/wakesteer firmware ...: the controller as aarch64 firmware (cross build, run under
# qemu-aarch64). Sourced by tools/wakesteer, whose helpers (die, note, apt_install,
# missing_packages, ensure_setup, ensure_built, run_in_netns, py) it uses. Only these commands
# install the cross toolchain; the native build and the README's commands never need it.

FIRMWARE_DIR="${WAKESTEER_FIRMWARE_BUILD_DIR:-$REPO_ROOT/build-aarch64}"
FIRMWARE_SYSROOT="$FIRMWARE_DIR/sysroot"   # LCM's arm64 packages, unpacked (dpkg -x)
FIRMWARE_LCM_DEBS=(liblcm1:arm64 liblcm-dev:arm64)

# The cross compilers, QEMU and the arm64 libraries that install beside the native ones (multi-arch).
FIRMWARE_REQUIREMENTS=(
  "gcc-aarch64-linux-gnu cmd:aarch64-linux-gnu-gcc"
  "g++-aarch64-linux-gnu cmd:aarch64-linux-gnu-g++"
  "qemu-user cmd:qemu-aarch64"
  "libnlopt-dev:arm64 file:/usr/lib/aarch64-linux-gnu/cmake/nlopt/NLoptConfig.cmake file:/usr/lib/aarch64-linux-gnu/libnlopt.so"
  "libglib2.0-dev:arm64 file:/usr/lib/aarch64-linux-gnu/pkgconfig/glib-2.0.pc file:/usr/lib/aarch64-linux-gnu/pkgconfig/gthread-2.0.pc"
  "libc6-dev:arm64 file:/lib/ld-linux-aarch64.so.1 file:/usr/lib/aarch64-linux-gnu/libc.so"
  "libstdc++6:arm64 file:/usr/lib/aarch64-linux-gnu/libstdc++.so.6"   # at run time, under qemu-aarch64 -L /
  "libsodium-dev:arm64 file:/usr/lib/aarch64-linux-gnu/pkgconfig/libsodium.pc"   # the messages' signatures
)

firmware_toolchain_present() {
  [ -z "$(missing_packages "${FIRMWARE_REQUIREMENTS[@]}")" ] &&
    [ -f "$FIRMWARE_SYSROOT/usr/lib/aarch64-linux-gnu/pkgconfig/lcm.pc" ]
}

# LCM's arm64 packages replace the native liblcm-dev and lcm-gen when installed (same paths, not
# multi-arch), so they are downloaded and unpacked into the build tree's sysroot; lcm.pc is pointed there.
firmware_lcm_sysroot() {
  local pc="$FIRMWARE_SYSROOT/usr/lib/aarch64-linux-gnu/pkgconfig/lcm.pc"
  [ -f "$pc" ] && return 0
  note "unpacking LCM's arm64 packages (${FIRMWARE_LCM_DEBS[*]}) into $FIRMWARE_SYSROOT"
  local debs="$FIRMWARE_DIR/debs"
  mkdir -p "$debs"
  # apt-get download writes into the current folder, as _apt where it can: a folder of our own
  (cd "$debs" && apt-get download -qq "${FIRMWARE_LCM_DEBS[@]}" 2>/dev/null) ||
    { as_root env DEBIAN_FRONTEND=noninteractive apt-get update -qq &&
      (cd "$debs" && apt-get download -qq "${FIRMWARE_LCM_DEBS[@]}" 2>/dev/null); } ||
    die "firmware: apt-get download ${FIRMWARE_LCM_DEBS[*]} failed (is arm64 a dpkg architecture? dpkg --print-foreign-architectures)"
  local deb
  for deb in "$debs"/*.deb; do dpkg -x "$deb" "$FIRMWARE_SYSROOT"; done
  sed -i "s|^prefix=/usr\$|prefix=$FIRMWARE_SYSROOT/usr|" "$pc"
  grep -q "^prefix=$FIRMWARE_SYSROOT/usr\$" "$pc" || die "firmware: unexpected $pc (no prefix=/usr line)"
}

firmware_setup() {
  local missing
  missing="$(missing_packages "${FIRMWARE_REQUIREMENTS[@]}")"
  # shellcheck disable=SC2086
  if [ -n "$missing" ]; then apt_install $missing; fi
  firmware_lcm_sysroot
}

firmware_build() {
  ensure_setup
  firmware_setup
  if [ ! -f "$FIRMWARE_DIR/build.ninja" ]; then
    cmake -S "$REPO_ROOT" -B "$FIRMWARE_DIR" -G Ninja \
      -DCMAKE_TOOLCHAIN_FILE="$REPO_ROOT/cmake/toolchains/aarch64-linux-gnu.cmake" \
      -DWAKESTEER_LCM_SYSROOT="$FIRMWARE_SYSROOT" -DWAKESTEER_FIRMWARE_ONLY=ON >/dev/null
  fi
  cmake --build "$FIRMWARE_DIR" -j "$JOBS" | { grep -vE '^\[[0-9]+/[0-9]+\]' || true; }
  return "${PIPESTATUS[0]}"
}

# The default test run's part: the aarch64 build's unit tests and its closed-loop comparison
# (tests/python/test_firmware.py) need build-aarch64/. Built when the cross toolchain is there;
# with CI=true (where a skipped test fails the run) installed first; elsewhere those tests skip,
# naming what is missing — the README's commands never install it.
firmware_for_tests() {
  export WAKESTEER_FIRMWARE_BUILD_DIR="$FIRMWARE_DIR"
  if [ "${CI:-}" = true ] || firmware_toolchain_present; then
    note "building the aarch64 firmware for its tests ($FIRMWARE_DIR)"
    firmware_build >&2 || die "firmware build failed"
  fi
}

# `firmware hil` is firmware_hil.py: python/wakesteer/reliability/hil.py is the soak rig's `hil` module.
firmware_script() {
  case "$1" in hil) echo firmware_hil.py ;; *) echo "$1.py" ;; esac
}

firmware_usage() {
  cat <<'EOF2'
usage: tools/wakesteer firmware <build|test|hil|report|timing|fault-trials> [options]

  build    cross-build the controller, its policy inference, libwake and their C/C++ tests for
           aarch64 into build-aarch64/ (installs gcc/g++-aarch64-linux-gnu, qemu-user, the arm64
           NLopt and GLib beside the native ones, LCM's arm64 packages unpacked into a sysroot)
  test     the aarch64 build's ctest, every test run under qemu-aarch64
  hil      the aarch64 controller under qemu-aarch64 against the native simulator, in a private
           network namespace, for the paper's cases: its yaw commands against the native
           controller's, bit for bit → JSON (--help for its options)
  report   the firmware's memory map: sections, heap at the end of init and after it, stack
           high-water mark per thread, for row3, grid4x4 and hornsrev1 → JSON (--help)
  timing   instructions retired per control decision, counted by QEMU, against the worst case
           from the loop bounds and a reference core's time → JSON (--help)
  fault-trials  tools/wakesteer fault-trials with the aarch64 controller under qemu-aarch64 (kill -9
           or stop the simulator, the controller, the trainer; its options)
EOF2
}

cmd_firmware() {
  local sub="${1:-}"
  [ $# -gt 0 ] && shift
  case "$sub" in
    build)
      case "${1:-}" in -h|--help) firmware_usage; return 0 ;; "") ;; *) die "firmware build: unknown option '$1'" ;; esac
      firmware_build ;;
    test)
      case "${1:-}" in -h|--help) firmware_usage; return 0 ;; esac
      firmware_build >&2
      ctest --test-dir "$FIRMWARE_DIR" --output-on-failure --no-tests=error -j "$JOBS" "$@" ;;
    hil|report|timing)
      case "${1:-}" in
        -h|--help) ensure_setup; py "$REPO_ROOT/tools/firmware/$(firmware_script "$sub")" --help; return 0 ;;
      esac
      ensure_setup
      ensure_built
      firmware_build >&2
      python_env
      export WAKESTEER_FIRMWARE_BUILD_DIR="$FIRMWARE_DIR"
      [ "$sub" != hil ] || with_run_key  # signed, as the native hil (the aarch64 controller verifies too)
      run_in_netns "$VENV_DIR/bin/python" "$REPO_ROOT/tools/firmware/$(firmware_script "$sub")" "$@" ;;
    fault-trials)
      case "${1:-}" in
        -h|--help) firmware_usage; return 0 ;;
      esac
      ensure_setup
      ensure_built
      firmware_build >&2
      python_env
      with_run_key "$@"  # signed, as the native fault trials
      # each trial makes its own namespace (as tools/wakesteer fault-trials)
      # paced trials at 50x (a step every 100 ms, not 50 ms): QEMU translates a restarted
      # controller's code afresh, and its first answers came later than 50 ms on a loaded host
      WAKESTEER_FAULT_TRIALS_PACE="${WAKESTEER_FAULT_TRIALS_PACE:-50}" \
      WAKESTEER_CONTROLLER_COMMAND="qemu-aarch64 -L / $FIRMWARE_DIR/controller/process/wakesteer-controller" \
        "$VENV_DIR/bin/wakesteer" fault-trials "$@" ;;
    -h|--help|help|"") firmware_usage ;;
    *) firmware_usage >&2; die "firmware: unknown command '$sub'" ;;
  esac
}
