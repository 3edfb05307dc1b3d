# The farm simulator: physics core (no LCM) and the process around it.
find_package(SUNDIALS 6.4 REQUIRED COMPONENTS cvode nvecserial)

add_library(wakesteer_sim_core STATIC
  core/ainslie.cpp
  core/turbulence.cpp
  core/scenario.cpp
  core/shared_tables.cpp
  core/failures.cpp
  core/farm.cpp)
target_include_directories(wakesteer_sim_core PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/core)
target_link_libraries(wakesteer_sim_core PUBLIC libwake SUNDIALS::cvode SUNDIALS::nvecserial
                                         PRIVATE wakesteer_common)  # wakesteer/angles.h
wakesteer_strict(wakesteer_sim_core)
# Same seed, bit-identical output on every machine: no fused multiply-adds behind our back.
target_compile_options(wakesteer_sim_core PRIVATE -ffp-contract=off)

add_subdirectory(process)
