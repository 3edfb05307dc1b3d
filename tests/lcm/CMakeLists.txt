# Tests of the LCM message set (lcm_types/). lcm_codec_tool is also used by
# tests/python/test_lcm_roundtrip.py, which finds it at <build>/tests/lcm/lcm_codec_tool.

add_library(wakesteer_msg_table STATIC msg_table.c)
target_link_libraries(wakesteer_msg_table PUBLIC wakesteer_lcm_check m)
wakesteer_strict(wakesteer_msg_table)

add_executable(lcm_codec_tool lcm_codec_tool.c)
target_link_libraries(lcm_codec_tool PRIVATE wakesteer_msg_table)
set_target_properties(lcm_codec_tool PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_CURRENT_BINARY_DIR})
wakesteer_strict(lcm_codec_tool)

add_executable(test_lcm_codec test_lcm_codec.c)
target_link_libraries(test_lcm_codec PRIVATE wakesteer_msg_table)
wakesteer_strict(test_lcm_codec)
add_test(NAME lcm_codec COMMAND test_lcm_codec)

add_executable(test_lcm_cpp test_lcm_cpp.cpp)
target_link_libraries(test_lcm_cpp PRIVATE wakesteer_lcm_cpp wakesteer_msg_table)
wakesteer_strict(test_lcm_cpp)
add_test(NAME lcm_cpp COMMAND test_lcm_cpp)

# The tool itself: encode from arguments, decode back, and refuse truncated bytes (exit 2).
# (in a cross build sh runs it through the emulator, ${_run})
list(JOIN CMAKE_CROSSCOMPILING_EMULATOR " " _run)
add_test(NAME lcm_codec_tool
  COMMAND sh -c "set -e
    ${_run} $0 encode yaw_command_t header.seq=5 n_turbines=2 yaw_offset_deg=20,15 valid=1,1 > cmd.bin
    ${_run} $0 decode yaw_command_t < cmd.bin | grep -q '\"seq\": 5'
    ${_run} $0 check yaw_command_t < cmd.bin > /dev/null
    head -c 20 cmd.bin > cut.bin
    set +e; ${_run} $0 decode yaw_command_t < cut.bin 2> /dev/null; test $? -eq 2"
    $<TARGET_FILE:lcm_codec_tool>
  WORKING_DIRECTORY ${CMAKE_CURRENT_BINARY_DIR})
