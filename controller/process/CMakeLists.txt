# The controller's LCM layer and options, as a library: the process links it, and so does the
# handler fuzz target (tests/fuzz), which drives it in-process over LCM's memq://.
add_library(wakesteer_ctrl_server STATIC server.cpp options.cpp)
target_include_directories(wakesteer_ctrl_server PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(wakesteer_ctrl_server PUBLIC wakesteer_ctrl_core wakesteer_lcm_cpp wakesteer_lcm_check
                                            PRIVATE wakesteer_common wakesteer_policy_file  # --policy FILE
                                            wakesteer_signed_lcm)  # --key FILE
# --mode lut's default table: the one shipped in this source tree
target_compile_definitions(wakesteer_ctrl_server PUBLIC WAKESTEER_DEFAULT_LUT="${PROJECT_SOURCE_DIR}/models/lut/row3.json")
wakesteer_strict(wakesteer_ctrl_server)

add_executable(wakesteer-controller main.cpp)
target_link_libraries(wakesteer-controller PRIVATE wakesteer_ctrl_server)
wakesteer_strict(wakesteer-controller)
