# The C policy's tests (controller/policy). include()d from tests/controller/CMakeLists.txt; needs the
# targets wakesteer_policy, wakesteer_policy_{file,emit,random} and wakesteer-policy-tool and the
# function wakesteer_policy_add_library() (controller/policy/CMakeLists.txt), wakesteer_strict(), and
# tests/common on the include path.
#
# test_policy         against wakesteer_policy (builtin NULL unless configured with WAKESTEER_POLICY_C)
# test_policy_builtin against a library built the firmware way: at build time the tool writes a random
#                     binary policy and turns it into C (the trainer's export does the same with real
#                     weights), wakesteer_policy_add_library() compiles that C in, and the test checks
#                     actions bit-identical to the binary file's.
# policy_tool_eval*   the tool's stdin/stdout evaluation (what the trainer's parity test will drive)
set(_policy_gen ${CMAKE_CURRENT_BINARY_DIR}/policy_generated)
set(_policy_bin ${_policy_gen}/test_policy_weights.bin)
set(_policy_c ${_policy_gen}/test_policy_weights.c)
file(MAKE_DIRECTORY ${_policy_gen})
add_custom_command(
  OUTPUT ${_policy_bin} ${_policy_c}
  COMMAND ${CMAKE_CROSSCOMPILING_EMULATOR} $<TARGET_FILE:wakesteer-policy-tool> random-binary ${_policy_bin} 20240917 9,256,256,3
  COMMAND ${CMAKE_CROSSCOMPILING_EMULATOR} $<TARGET_FILE:wakesteer-policy-tool> to-c ${_policy_bin} ${_policy_c}
  DEPENDS wakesteer-policy-tool
  COMMENT "policy: random 9-256-256-3 test policy, binary and C source"
  VERBATIM)
wakesteer_policy_add_library(wakesteer_policy_test_builtin ${_policy_c})

# Under an emulator (the aarch64 build under qemu-aarch64) the 256-wide layers run ~30 times slower.
if(CMAKE_CROSSCOMPILING_EMULATOR)
  set(_policy_test_timeout_s 1800)
else()
  set(_policy_test_timeout_s 120)
endif()
foreach(variant IN ITEMS plain builtin)
  if(variant STREQUAL "plain")
    set(exe test_policy)
    set(lib wakesteer_policy)
  else()
    set(exe test_policy_builtin)
    set(lib wakesteer_policy_test_builtin)
  endif()
  add_executable(${exe} ${CMAKE_CURRENT_LIST_DIR}/test_policy.c)
  target_link_libraries(${exe} PRIVATE ${lib} wakesteer_policy_file wakesteer_policy_emit wakesteer_policy_random)
  set_target_properties(${exe} PROPERTIES C_STANDARD 99 C_STANDARD_REQUIRED ON C_EXTENSIONS OFF)
  target_compile_options(${exe} PRIVATE -ffp-contract=off) # its exact float checks
  target_compile_definitions(${exe} PRIVATE TEST_POLICY_TMP_PREFIX="${exe}_tmp_")
  if(variant STREQUAL "builtin")
    target_compile_definitions(${exe} PRIVATE TEST_POLICY_BUILTIN_BIN="${_policy_bin}"
                                              TEST_POLICY_BUILTIN_C="${_policy_c}")
  endif()
  if(WAKESTEER_SANITIZE)
    target_compile_definitions(${exe} PRIVATE WAKESTEER_TEST_NO_ALLOC_COUNT)
  endif()
  wakesteer_strict(${exe})
  add_test(NAME ${exe} COMMAND ${exe} WORKING_DIRECTORY ${CMAKE_CURRENT_BINARY_DIR})
  set_tests_properties(${exe} PROPERTIES LABELS "controller" TIMEOUT ${_policy_test_timeout_s})
endforeach()

# Each prints the tool's output, then its exit status, so the regular expression checks both.
# (sh runs the tool itself: in a cross build through the emulator, ${_run})
list(JOIN CMAKE_CROSSCOMPILING_EMULATOR " " _run)
add_test(NAME policy_tool_eval
         COMMAND sh -c "printf '0 0 0 0 0 0 0 0 0\\n0.5 -0.5 0.25 1 -1 0 0.125 0.75 -0.875\\n' | ${_run} \"$1\" eval \"$2\"; echo rc=$?"
                 sh $<TARGET_FILE:wakesteer-policy-tool> ${_policy_bin})
add_test(NAME policy_tool_eval_refuses_nan
         COMMAND sh -c "printf '0 0 0 nan 0 0 0 0 0\\n' | ${_run} \"$1\" eval \"$2\"; echo rc=$?"
                 sh $<TARGET_FILE:wakesteer-policy-tool> ${_policy_bin})
set(_num "-?[0-9][0-9.e+-]*")
set_tests_properties(policy_tool_eval PROPERTIES LABELS "controller" TIMEOUT 30
  PASS_REGULAR_EXPRESSION "^${_num} ${_num} ${_num}\n${_num} ${_num} ${_num}\nrc=0\n$")
set_tests_properties(policy_tool_eval_refuses_nan PROPERTIES LABELS "controller" TIMEOUT 30
  PASS_REGULAR_EXPRESSION "^error: non-finite observation\nrc=3\n$")

# The firmware's link: inference and the generated weights only; the executable linking is the check
# that inference needs nothing of the tool side, and nm checks the libraries the controller's core
# links (no tool-side function, no file I/O). The same check on the file library must fail: it can.
add_executable(test_policy_firmware ${CMAKE_CURRENT_LIST_DIR}/test_policy_firmware.c)
target_link_libraries(test_policy_firmware PRIVATE wakesteer_policy_test_builtin)
set_target_properties(test_policy_firmware PROPERTIES C_STANDARD 99 C_STANDARD_REQUIRED ON C_EXTENSIONS OFF)
wakesteer_strict(test_policy_firmware)
add_test(NAME test_policy_firmware COMMAND test_policy_firmware)
add_test(NAME policy_inference_links_no_tool_side
         COMMAND sh ${CMAKE_CURRENT_LIST_DIR}/check_policy_symbols.sh ${CMAKE_NM}
                 $<TARGET_FILE:wakesteer_policy_inference> $<TARGET_FILE:wakesteer_policy>)
add_test(NAME policy_symbol_check_finds_the_file_library
         COMMAND sh ${CMAKE_CURRENT_LIST_DIR}/check_policy_symbols.sh ${CMAKE_NM}
                 $<TARGET_FILE:wakesteer_policy_file>)
set_tests_properties(policy_symbol_check_finds_the_file_library PROPERTIES
  PASS_REGULAR_EXPRESSION "tool-side symbols in .* T policy_load_file\n")
set_tests_properties(test_policy_firmware policy_inference_links_no_tool_side
                     policy_symbol_check_finds_the_file_library PROPERTIES LABELS "controller" TIMEOUT 30)
