# The LCM server and the options it takes, as a library: the process links it, and so does the
# handler fuzz target (tests/fuzz), which drives the server in-process over LCM's memq://.
add_library(wakesteer_sim_server STATIC options.cpp lcm_server.cpp)
target_include_directories(wakesteer_sim_server PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(wakesteer_sim_server PUBLIC wakesteer_sim_core wakesteer_lcm_cpp wakesteer_lcm_check
                                           PRIVATE wakesteer_common wakesteer_signed_lcm)  # --key FILE
wakesteer_strict(wakesteer_sim_server)

add_executable(wakesteer-sim main.cpp standalone.cpp)
target_link_libraries(wakesteer-sim PRIVATE wakesteer_sim_server wakesteer_common)
wakesteer_strict(wakesteer-sim)
