cmake_minimum_required(VERSION 3.20)
# C is required as well as C++: SUNDIALSConfig asks for OpenMP::OpenMP_C, and lcm-gen emits C.
project(wakesteer VERSION 0.2.0 LANGUAGES C CXX)

if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_C_STANDARD 99)
set(CMAKE_C_STANDARD_REQUIRED ON)
set(CMAKE_POSITION_INDEPENDENT_CODE ON)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)

option(WAKESTEER_SANITIZE "Build with AddressSanitizer + UndefinedBehaviorSanitizer" OFF)
option(WAKESTEER_WERROR "Treat warnings in the project's own code as errors" ON)
option(WAKESTEER_BUILD_TESTS "Build the C/C++ tests (ctest)" ON)
# The firmware set: libwake, the message types, the controller (cores, policy inference, process)
# and their C/C++ tests; no simulator (nor SUNDIALS), no tools. The aarch64 cross build
# (cmake/toolchains/aarch64-linux-gnu.cmake, tools/wakesteer firmware build) is configured so.
option(WAKESTEER_FIRMWARE_ONLY "Build only the firmware set (the controller, libwake, messages, their tests)" OFF)

# One rounding per operation everywhere: no fused multiply-adds, which GCC forms by default on
# aarch64 (and on x86-64 with FMA in -march) and which change results in the last bits. With it the
# native and the aarch64 build compute the same numbers (tools/wakesteer firmware hil compares
# their yaw commands bit for bit); x86-64's baseline has no FMA, so the native code is unchanged.
add_compile_options(-ffp-contract=off)

include(cmake/WakesteerWarnings.cmake)   # wakesteer_strict(<target>): warnings (fatal) for our own code

if(WAKESTEER_SANITIZE)
  # vptr is left out: LCM's own lcm-cpp-impl.hpp (Debian liblcm-dev 1.3.1) casts its subscription
  # objects in a way UBSan's vptr check flags inside every raw-buffer subscription callback.
  # float-cast-overflow (a double out of an integer's range converted to it: undefined) is not part
  # of GCC's "undefined" set; the handler fuzz target (tests/fuzz) needs it to see NaN/Inf indices.
  add_compile_options(-fsanitize=address,undefined,float-cast-overflow -fno-sanitize=vptr -fno-omit-frame-pointer
                      -fno-sanitize-recover=undefined,float-cast-overflow)
  add_link_options(-fsanitize=address,undefined,float-cast-overflow)
endif()

find_package(Eigen3 3.3 REQUIRED NO_MODULE)
find_package(NLopt 2.7 REQUIRED)
find_package(PkgConfig REQUIRED)
pkg_check_modules(LCM REQUIRED IMPORTED_TARGET lcm>=1.3)   # Debian ships no lcmConfig.cmake
# lcm-gen of the same LCM as the C library: the PyPI lcm wheel brings an lcm-gen of its own
# (site-packages/bin) whose C++ does not compile against Debian's liblcm 1.3 headers.
pkg_get_variable(LCM_PREFIX lcm prefix)
find_program(LCM_GEN lcm-gen HINTS ${LCM_PREFIX}/bin NO_DEFAULT_PATH)
find_program(LCM_GEN lcm-gen REQUIRED)
find_package(nlohmann_json 3.10 REQUIRED)   # JSON lines of the tools (header-only)

if(WAKESTEER_BUILD_TESTS)
  enable_testing()
endif()

# Bottom layer: messages and the wake library. Processes and tools stand on them.
add_subdirectory(common)
add_subdirectory(lcm_types)
add_subdirectory(libwake)
if(WAKESTEER_FIRMWARE_ONLY)
  set(_wakesteer_parts controller)
else()
  set(_wakesteer_parts simulator controller)
endif()
foreach(part ${_wakesteer_parts})
  if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/${part}/CMakeLists.txt)
    add_subdirectory(${part})
  endif()
endforeach()
if(NOT WAKESTEER_FIRMWARE_ONLY)
  add_subdirectory(tools)
endif()
if(SKBUILD)  # pip install . (scikit-build-core): the Python package's compiled parts
  add_subdirectory(python)
endif()
if(WAKESTEER_BUILD_TESTS)
  add_subdirectory(tests)
endif()
