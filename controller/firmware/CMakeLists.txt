# wakesteer-controller-monitor: the controller process (its main, its code) with the firmware
# monitor linked in (monitor.c: heap counts, painted stacks, per-decision markers); used by
# tools/wakesteer firmware report / timing, natively and in the aarch64 build. It interposes the
# allocator and pthread_create, so not in the sanitizer build.
if(NOT WAKESTEER_SANITIZE)
  add_executable(wakesteer-controller-monitor ${CMAKE_CURRENT_SOURCE_DIR}/../process/main.cpp monitor.c)
  target_link_libraries(wakesteer-controller-monitor PRIVATE wakesteer_ctrl_server wakesteer_lcm_cpp ${CMAKE_DL_LIBS})
  set_target_properties(wakesteer-controller-monitor PROPERTIES ENABLE_EXPORTS ON  # markers, interposers
                        C_STANDARD 99 C_EXTENSIONS ON)
  wakesteer_strict(wakesteer-controller-monitor)
endif()

# wakesteer-fw-units: the MPC decision's units of work between the counter's markers (the worst
# case of tools/wakesteer firmware timing is put together from them).
add_executable(wakesteer-fw-units bound_main.cpp)
target_link_libraries(wakesteer-fw-units PRIVATE wakesteer_ctrl_server wakesteer_policy_file)
set_target_properties(wakesteer-fw-units PROPERTIES ENABLE_EXPORTS ON)  # the markers
wakesteer_strict(wakesteer-fw-units)
