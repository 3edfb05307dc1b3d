# Tools on top of the libraries: the JSON-line tools (jsonl/) and the benchmarks (bench/); the launcher calls them.
add_executable(wakesteer-steady-yaw jsonl/steady_yaw_opt.cpp)
target_link_libraries(wakesteer-steady-yaw PRIVATE libwake NLopt::nlopt)
wakesteer_strict(wakesteer-steady-yaw)

add_executable(wakesteer-bench-wake bench/bench_wake.cpp)
target_link_libraries(wakesteer-bench-wake PRIVATE libwake)
wakesteer_strict(wakesteer-bench-wake)

if(TARGET wakesteer_sim_core)
  add_executable(wakesteer-bench-sim bench/bench_sim.cpp)
  target_link_libraries(wakesteer-bench-sim PRIVATE wakesteer_sim_core)
  wakesteer_strict(wakesteer-bench-sim)
endif()

if(TARGET wakesteer_ctrl_core)
  add_executable(wakesteer-mpc-cost jsonl/mpc_cost.cpp)
  target_link_libraries(wakesteer-mpc-cost PRIVATE wakesteer_ctrl_core nlohmann_json::nlohmann_json)
  wakesteer_strict(wakesteer-mpc-cost)
endif()
if(TARGET wakesteer_ctrl_core AND NOT WAKESTEER_SANITIZE)
  add_executable(wakesteer-bench-mpc bench/bench_mpc.cpp)
  target_link_libraries(wakesteer-bench-mpc PRIVATE wakesteer_ctrl_core wakesteer_common)
  wakesteer_strict(wakesteer-bench-mpc)
endif()

# The QEMU plugin that counts the aarch64 controller's instructions per decision
# (tools/wakesteer firmware timing); a host library, loaded by qemu-aarch64 -plugin.
add_library(wakesteer-qemu-insn MODULE firmware/insn_count.c)
set_target_properties(wakesteer-qemu-insn PROPERTIES C_STANDARD 99 C_EXTENSIONS OFF)
wakesteer_strict(wakesteer-qemu-insn)

add_executable(wakesteer-bench-sign bench/bench_sign.cpp)
target_link_libraries(wakesteer-bench-sign PRIVATE wakesteer_signing wakesteer_lcm_cpp)
wakesteer_strict(wakesteer-bench-sign)
