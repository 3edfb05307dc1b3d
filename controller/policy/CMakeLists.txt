# controller/policy: the SAC actor's deterministic inference in plain C99 (policy.h documents the
# arithmetic and lists the libraries; policy_file.h the binary file). add_subdirectory()d from
# controller/CMakeLists.txt; needs wakesteer_strict() (cmake/WakesteerWarnings.cmake).
#
# Firmware build: -DWAKESTEER_POLICY_C=path/to/policy_weights.c (written by
# `wakesteer-policy-tool to-c POLICY.bin policy_weights.c`) compiles that policy into wakesteer_policy;
# wakesteer_policy_builtin() returns it, and NULL without the option. A relative path on the cmake
# command line is taken from the directory cmake runs in (CMake's rule for FILEPATH cache entries).
set(WAKESTEER_POLICY_C "" CACHE FILEPATH
    "C source with policy weights to compile into wakesteer_policy (from wakesteer-policy-tool to-c); empty: none")

# The C99 policy libraries share their settings: C99, the same float operations on every machine and
# compiler flag set (no fused multiply-adds), libm.
function(_wakesteer_policy_c99 name)
  set_target_properties(${name} PROPERTIES C_STANDARD 99 C_STANDARD_REQUIRED ON C_EXTENSIONS OFF)
  target_compile_options(${name} PRIVATE -ffp-contract=off)
  if(UNIX)
    target_link_libraries(${name} PUBLIC m) # tanhf, sqrtf
  endif()
  wakesteer_strict(${name})
endfunction()

# Inference and the descriptor's checks (policy.h), without a builtin policy: what every other
# policy library builds on, so that one link has one copy of it whatever builtin it carries.
add_library(wakesteer_policy_inference STATIC policy.c)
target_include_directories(wakesteer_policy_inference PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
_wakesteer_policy_c99(wakesteer_policy_inference)

# The tool side: the binary file (policy_file.h), the firmware C emitter (policy_emit.h) and the
# seeded random networks (policy_random.h). The controller's core links none of them.
add_library(wakesteer_policy_file STATIC policy_file.c)
target_link_libraries(wakesteer_policy_file PUBLIC wakesteer_policy_inference)
_wakesteer_policy_c99(wakesteer_policy_file)
add_library(wakesteer_policy_emit STATIC policy_emit.c)
target_link_libraries(wakesteer_policy_emit PUBLIC wakesteer_policy_inference PRIVATE wakesteer_policy_file)
_wakesteer_policy_c99(wakesteer_policy_emit)
add_library(wakesteer_policy_random STATIC policy_random.c)
target_link_libraries(wakesteer_policy_random PUBLIC wakesteer_policy_inference)
_wakesteer_policy_c99(wakesteer_policy_random)

# wakesteer_policy_add_library(<name> <weights.c or "">): the inference library with the given
# weights compiled in as wakesteer_policy_builtin() (or none). Used for wakesteer_policy below and by
# tests/controller/policy.cmake for a test build with generated weights. Users get the include
# directory and the compile definition WAKESTEER_POLICY_HAS_BUILTIN (0 or 1).
function(wakesteer_policy_add_library name weights_c)
  set(dir ${CMAKE_CURRENT_FUNCTION_LIST_DIR})
  if(weights_c)
    set(builtin ${weights_c})
    set(has_builtin 1)
  else()
    set(builtin ${dir}/policy_builtin_none.c)
    set(has_builtin 0)
  endif()
  add_library(${name} STATIC ${builtin})
  target_link_libraries(${name} PUBLIC wakesteer_policy_inference)
  target_compile_definitions(${name} PUBLIC WAKESTEER_POLICY_HAS_BUILTIN=${has_builtin})
  _wakesteer_policy_c99(${name})
endfunction()

set(_wakesteer_policy_weights "")
if(WAKESTEER_POLICY_C)
  get_filename_component(_wakesteer_policy_weights "${WAKESTEER_POLICY_C}" ABSOLUTE BASE_DIR "${CMAKE_SOURCE_DIR}")
  if(NOT EXISTS "${_wakesteer_policy_weights}")
    message(FATAL_ERROR "WAKESTEER_POLICY_C: no such file: ${_wakesteer_policy_weights}")
  endif()
  message(STATUS "wakesteer_policy: compiling in the policy ${_wakesteer_policy_weights}")
endif()
wakesteer_policy_add_library(wakesteer_policy "${_wakesteer_policy_weights}")

add_executable(wakesteer-policy-tool policy_tool.c)
target_link_libraries(wakesteer-policy-tool PRIVATE wakesteer_policy wakesteer_policy_file wakesteer_policy_emit
                                                    wakesteer_policy_random)
set_target_properties(wakesteer-policy-tool PROPERTIES C_STANDARD 99 C_STANDARD_REQUIRED ON C_EXTENSIONS OFF)
wakesteer_strict(wakesteer-policy-tool)
