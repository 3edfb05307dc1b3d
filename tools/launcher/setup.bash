# The launcher's set-up and build (sourced by tools/wakesteer): the Debian packages, the venv with
# the package in it, the CMake build. Everything after them is Python's (wakesteer.cli).

# Debian packages the build, the tests and the LCM namespace need, each with what shows it is
# there: a command (cmd:), a pkg-config module (pc:), a file (file:, a glob), a Python module of the
# system python3 (py:). What is found counts, not dpkg's records: once a foreign architecture is
# added (arm64 for `firmware`), dpkg-query answers a line per architecture for multi-arch packages.
APT_REQUIREMENTS=(
  "cmake cmd:cmake"
  "ninja-build cmd:ninja"
  "pkg-config cmd:pkg-config"
  "g++ cmd:g++"
  "gcc cmd:gcc"
  "libeigen3-dev pc:eigen3 file:/usr/share/eigen3/cmake/Eigen3Config.cmake"
  "libnlopt-dev pc:nlopt file:/usr/lib/*-linux-gnu*/cmake/nlopt/NLoptConfig.cmake"
  "liblcm-dev pc:lcm file:/usr/include/lcm/lcm.h"
  "liblcm-bin cmd:lcm-gen cmd:lcm-logger"
  "libsundials-dev file:/usr/lib/*-linux-gnu*/cmake/sundials/SUNDIALSConfig.cmake file:/usr/include/cvode/cvode.h"
  "libglib2.0-dev pc:glib-2.0 pc:gthread-2.0"
  "nlohmann-json3-dev file:/usr/share/cmake/nlohmann_json/nlohmann_jsonConfig.cmake file:/usr/include/nlohmann/json.hpp"
  "libsodium-dev pc:libsodium file:/usr/include/sodium.h"   # the messages' HMAC-SHA-256 (common/src/signing.c)
  "python3 cmd:python3"
  "python3-venv py:venv py:ensurepip"
  "python3-pip py:pip"
  "iproute2 cmd:ip"
  "util-linux cmd:unshare cmd:nsenter"
  # spy: lcm-spy, its charts, javac and AWT with X11 (the headless JDK has none); its test
  "liblcm-java file:/usr/share/java/lcm.jar"
  "libjchart2d-java file:/usr/share/java/jchart2d.jar"
  "default-jdk cmd:javac file:/usr/lib/jvm/default-java/lib/libawt_xawt.so"
  "xvfb cmd:Xvfb"
)


as_root() { if [ "$(id -u)" -eq 0 ]; then "$@"; else sudo "$@"; fi; }

# ---------------------------------------------------------------------------------------- setup
# present SPEC: is what SPEC names there? (cmd:NAME, pc:MODULE, file:GLOB, py:MODULE; the py:
# answers come from PY_ABSENT, which missing_packages fills with one python3 call — its start-up
# is half a second under pyenv)
present() {
  local kind="${1%%:*}" what="${1#*:}"
  case "$kind" in
    cmd) command -v "$what" >/dev/null 2>&1 ;;
    pc) command -v pkg-config >/dev/null 2>&1 && pkg-config --exists "$what" 2>/dev/null ;;
    file) compgen -G "$what" >/dev/null ;;
    py) [[ " $PY_ABSENT " != *" $what "* ]] ;;
    *) die "internal: unknown requirement kind '$1'" ;;
  esac
}

# missing_packages REQUIREMENT...: the package of each "PACKAGE SPEC..." (default APT_REQUIREMENTS)
# whose SPECs are not all met
missing_packages() {
  local req spec pkg specs modules=()
  [ $# -gt 0 ] || set -- "${APT_REQUIREMENTS[@]}"
  for req in "$@"; do
    read -r -a specs <<< "$req"  # (read: the file: globs are not expanded here)
    for spec in "${specs[@]:1}"; do [[ "$spec" != py:* ]] || modules+=("${spec#py:}"); done
  done
  PY_ABSENT="${modules[*]}"
  if [ ${#modules[@]} -gt 0 ] && command -v python3 >/dev/null 2>&1; then
    PY_ABSENT="$(python3 -c 'import importlib.util as u, sys
print(" ".join(m for m in sys.argv[1:] if u.find_spec(m) is None))' "${modules[@]}" 2>/dev/null || echo "${modules[*]}")"
  fi
  for req in "$@"; do
    read -r -a specs <<< "$req"
    pkg="${specs[0]}"
    for spec in "${specs[@]:1}"; do
      if ! present "$spec"; then echo "$pkg"; break; fi
    done
  done
}

# apt_install PACKAGE...: apt-get (sudo when not root) installs them; packages named :arm64 add
# that foreign architecture first.
apt_install() {
  note "installing Debian packages: $*"
  command -v apt-get >/dev/null || die "apt-get not found: install these packages by hand: $*"
  case " $* " in
    *:arm64\ *) dpkg --print-foreign-architectures | grep -qx arm64 || as_root dpkg --add-architecture arm64 ;;
  esac
  as_root env DEBIAN_FRONTEND=noninteractive apt-get update -qq
  as_root env DEBIAN_FRONTEND=noninteractive apt-get install -y -qq --no-install-recommends "$@" >/dev/null
}

# The editable install is redone when what it installs changes: the requirements, the package
# map (pyproject.toml), the compiled parts it installs (python/CMakeLists.txt) or the message
# types (lcm_types/msg: their generated Python is installed as a copy, wakesteer_msgs).
requirements_stamp() {
  cat "$REPO_ROOT/pyproject.toml" "$REPO_ROOT/python/CMakeLists.txt" "$REPO_ROOT"/lcm_types/msg/*.lcm | sha256sum | cut -d' ' -f1
}

setup_needed() {
  [ -n "$(missing_packages)" ] && return 0
  [ -x "$VENV_DIR/bin/python" ] || return 0
  [ "$(cat "$VENV_DIR/.wakesteer-requirements" 2>/dev/null)" = "$(requirements_stamp)" ] || return 0
  return 1
}

cmd_setup() {
  case "${1:-}" in -h|--help) echo "usage: tools/wakesteer setup   (idempotent; quick once done)"; return 0;; esac
  local missing
  missing="$(missing_packages)"
  # shellcheck disable=SC2086
  if [ -n "$missing" ]; then apt_install $missing; fi
  if [ ! -x "$VENV_DIR/bin/python" ]; then
    note "creating the Python venv $VENV_DIR"
    python3 -m venv "$VENV_DIR"
  fi
  local stamp
  stamp="$(requirements_stamp)"
  if [ "$(cat "$VENV_DIR/.wakesteer-requirements" 2>/dev/null)" != "$stamp" ]; then
    note "installing the wakesteer package editable (pip install -e .[test,cluster]; it builds $BUILD_DIR; torch is large: a few minutes the first time)"
    "$VENV_DIR/bin/python" -m pip install -q --upgrade pip
    # The build tree is the launcher's (tools/wakesteer build rebuilds it; wakesteer.common.paths finds
    # it), with the C/C++ tests and warnings as errors, as `tools/wakesteer build` configures it.
    CMAKE_BUILD_PARALLEL_LEVEL="$JOBS" "$VENV_DIR/bin/python" -m pip install -q -e "$REPO_ROOT[test,cluster]" \
      -Cbuild-dir="$BUILD_DIR" -Ccmake.define.WAKESTEER_BUILD_TESTS=ON -Ccmake.define.WAKESTEER_WERROR=ON
    echo "$stamp" > "$VENV_DIR/.wakesteer-requirements"
  fi
}

ensure_setup() { if setup_needed; then cmd_setup; fi; }

# ---------------------------------------------------------------------------------------- build
cmd_build() {
  local sanitize=0
  while [ $# -gt 0 ]; do
    case "$1" in
      --sanitize) sanitize=1 ;;
      -h|--help) echo "usage: tools/wakesteer build [--sanitize]   (Release; --sanitize: ASan+UBSan build in build-asan/)"; return 0 ;;
      *) die "build: unknown option '$1'" ;;
    esac
    shift
  done
  ensure_setup
  local dir="$BUILD_DIR" extra=()
  if [ "$sanitize" = 1 ]; then
    dir="${BUILD_DIR}-asan"
    extra=(-DWAKESTEER_SANITIZE=ON -DCMAKE_BUILD_TYPE=RelWithDebInfo)
  fi
  if [ ! -f "$dir/build.ninja" ]; then
    cmake -S "$REPO_ROOT" -B "$dir" -G Ninja "${extra[@]}" >/dev/null
  fi
  cmake --build "$dir" -j "$JOBS" | { grep -vE '^\[[0-9]+/[0-9]+\]' || true; }
  return "${PIPESTATUS[0]}"
}

ensure_built() { cmd_build >&2; }
