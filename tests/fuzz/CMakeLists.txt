# The LCM handler fuzz target: wakesteer-sim's and wakesteer-controller's servers in-process on
# LCM's memq:// (their libraries wakesteer_sim_server and wakesteer_ctrl_server). ctest runs a short
# round (2000 inputs a handler); `tools/wakesteer fuzz` the long one in the sanitizer build.
if(NOT TARGET wakesteer_sim_server OR NOT TARGET wakesteer_ctrl_server)
  return()
endif()

add_executable(wakesteer-fuzz-handlers fuzz_handlers.cpp fuzz_gen.cpp fuzz_sim.cpp fuzz_sim_msgs.cpp
                                       fuzz_ctrl.cpp fuzz_ctrl_msgs.cpp)
target_link_libraries(wakesteer-fuzz-handlers PRIVATE wakesteer_sim_server wakesteer_ctrl_server wakesteer_common
                                                      wakesteer_policy_random)
wakesteer_strict(wakesteer-fuzz-handlers)

set(WAKESTEER_FUZZ_HANDLERS sim_control yaw_command farm_measurements inflow_truth inflow_estimate yaw_rate_action
    sim_state)
foreach(handler IN LISTS WAKESTEER_FUZZ_HANDLERS)
  add_test(NAME fuzz_${handler}
           COMMAND wakesteer-fuzz-handlers --handler ${handler} --inputs 2000 --seed 1)
  set_tests_properties(fuzz_${handler} PROPERTIES LABELS "fuzz" TIMEOUT 300)
endforeach()
