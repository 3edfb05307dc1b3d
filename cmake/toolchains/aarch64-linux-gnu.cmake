# Cross build for aarch64 (64-bit Arm Linux, e.g. an industrial Cortex-A53 board) on a Debian host:
#   cmake -S . -B build-aarch64 -G Ninja -DCMAKE_TOOLCHAIN_FILE=cmake/toolchains/aarch64-linux-gnu.cmake \
#         -DWAKESTEER_LCM_SYSROOT=<dir>
# (`tools/wakesteer firmware build` does this and installs what it needs.) Compilers: Debian's
# gcc/g++-aarch64-linux-gnu. Libraries: Debian's multi-arch arm64 packages (libnlopt-dev:arm64,
# libglib2.0-dev:arm64 in /usr/lib/aarch64-linux-gnu, beside the native ones); Eigen and
# nlohmann_json are header-only and taken from the host. LCM's arm64 packages cannot be installed
# beside the native ones (they replace lcm-gen), so they are unpacked into WAKESTEER_LCM_SYSROOT
# and pkg-config finds lcm.pc there. lcm-gen is the host's. Tests and build-time tools run under
# qemu-aarch64 (CMAKE_CROSSCOMPILING_EMULATOR).
set(CMAKE_SYSTEM_NAME Linux)
set(CMAKE_SYSTEM_PROCESSOR aarch64)
set(CMAKE_LIBRARY_ARCHITECTURE aarch64-linux-gnu)

set(CMAKE_C_COMPILER aarch64-linux-gnu-gcc)
set(CMAKE_CXX_COMPILER aarch64-linux-gnu-g++)

set(WAKESTEER_LCM_SYSROOT "" CACHE PATH "Directory into which liblcm1:arm64 and liblcm-dev:arm64 were unpacked (dpkg -x)")
list(APPEND CMAKE_TRY_COMPILE_PLATFORM_VARIABLES WAKESTEER_LCM_SYSROOT)

# pkg-config: the arm64 .pc files only (the host's would hand out x86-64 libraries).
set(_wakesteer_pc_dirs /usr/lib/aarch64-linux-gnu/pkgconfig /usr/share/pkgconfig)
if(WAKESTEER_LCM_SYSROOT)
  list(PREPEND _wakesteer_pc_dirs ${WAKESTEER_LCM_SYSROOT}/usr/lib/aarch64-linux-gnu/pkgconfig)
endif()
list(JOIN _wakesteer_pc_dirs ":" _wakesteer_pc_path)
set(ENV{PKG_CONFIG_LIBDIR} "${_wakesteer_pc_path}")
set(ENV{PKG_CONFIG_PATH} "")

# Programs (lcm-gen, sh) from the host; libraries and headers from the arm64 locations.
set(CMAKE_FIND_ROOT_PATH_MODE_PROGRAM NEVER)

# QEMU_LD_PREFIX: the loader and libc of Debian's libc6:arm64 (multi-arch, installed with the
# arm64 libraries) live in /; qemu-aarch64 maps the program's interpreter path under it.
find_program(WAKESTEER_QEMU_AARCH64 qemu-aarch64 REQUIRED)
set(CMAKE_CROSSCOMPILING_EMULATOR ${WAKESTEER_QEMU_AARCH64} -L /)
