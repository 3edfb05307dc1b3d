# Unit tests of the controller's cores.
add_executable(test_ctrl_mpc test_mpc.cpp)
target_link_libraries(test_ctrl_mpc PRIVATE wakesteer_ctrl_core)
wakesteer_strict(test_ctrl_mpc)
add_test(NAME ctrl_mpc COMMAND test_ctrl_mpc)

add_executable(test_ctrl_plausibility test_plausibility.cpp)
target_link_libraries(test_ctrl_plausibility PRIVATE wakesteer_ctrl_core)
wakesteer_strict(test_ctrl_plausibility)
add_test(NAME ctrl_plausibility COMMAND test_ctrl_plausibility)

if(NOT WAKESTEER_SANITIZE)  # it interposes the allocator
  add_executable(test_ctrl_control test_control.cpp)
  target_link_libraries(test_ctrl_control PRIVATE wakesteer_ctrl_core wakesteer_policy_random)
  wakesteer_strict(test_ctrl_control)
  add_test(NAME ctrl_control COMMAND test_ctrl_control)
  # A whole solve's allocations at 80 turbines, DIRECT's included.
  add_executable(test_ctrl_mpc_alloc test_mpc_alloc.cpp)
  target_link_libraries(test_ctrl_mpc_alloc PRIVATE wakesteer_ctrl_core)
  wakesteer_strict(test_ctrl_mpc_alloc)
  add_test(NAME ctrl_mpc_alloc COMMAND test_ctrl_mpc_alloc)
  # The MPC's DIRECT against NLopt's, the reference it follows (NLopt: linked by this test only).
  # Natively only: Debian's arm64 NLopt is built with fused multiply-adds, so it is no bit-exact
  # reference there (the firmware's in-the-loop test shows the aarch64 DIRECT equal to the native one).
  if(NOT CMAKE_CROSSCOMPILING)
    add_executable(test_ctrl_direct test_direct.cpp)
    target_link_libraries(test_ctrl_direct PRIVATE wakesteer_ctrl_core NLopt::nlopt)
    wakesteer_strict(test_ctrl_direct)
    add_test(NAME ctrl_direct COMMAND test_ctrl_direct)
  endif()
endif()

if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/policy.cmake)
  include(${CMAKE_CURRENT_SOURCE_DIR}/policy.cmake)
endif()

add_executable(test_ctrl_observation test_observation.cpp)
target_link_libraries(test_ctrl_observation PRIVATE wakesteer_ctrl_core)
wakesteer_strict(test_ctrl_observation)
add_test(NAME ctrl_observation COMMAND test_ctrl_observation)

add_executable(test_ctrl_estimator test_estimator.cpp)
target_link_libraries(test_ctrl_estimator PRIVATE wakesteer_ctrl_core)
wakesteer_strict(test_ctrl_estimator)
add_test(NAME ctrl_estimator COMMAND test_ctrl_estimator)

add_executable(test_ctrl_segment_tracker test_segment_tracker.cpp)
target_link_libraries(test_ctrl_segment_tracker PRIVATE wakesteer_ctrl_core)
wakesteer_strict(test_ctrl_segment_tracker)
add_test(NAME ctrl_segment_tracker COMMAND test_ctrl_segment_tracker)
