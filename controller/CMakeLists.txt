# The supervisory controller: pure cores (MPC, policy, safety) and the process around them.
add_library(wakesteer_ctrl_core STATIC core/direct.cpp core/mpc.cpp core/mpc_reach.cpp core/mpc_subproblem.cpp core/safety.cpp core/control.cpp core/plausibility.cpp core/observation.cpp
                                      core/inflow_estimator.cpp core/segment_tracker.cpp core/yaw_table.cpp)
target_include_directories(wakesteer_ctrl_core PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/core)
target_link_libraries(wakesteer_ctrl_core PUBLIC libwake wakesteer_policy wakesteer_common  # angles.h
                                          PRIVATE nlohmann_json::nlohmann_json)  # the yaw table's file, at init
wakesteer_strict(wakesteer_ctrl_core)

if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/policy/CMakeLists.txt)
  add_subdirectory(policy)
endif()
add_subdirectory(process)
add_subdirectory(firmware)  # the monitor build of the process (memory, instruction counts)
