# Inflow scenario tests (simulator/core/scenario.{hpp,cpp}). A fragment: include() it from
# tests/simulator/CMakeLists.txt, after the library target wakesteer_sim_core (simulator/core/*.cpp)
# exists. Paths are relative to this file, so it works from any including directory.
add_executable(test_scenario ${CMAKE_CURRENT_LIST_DIR}/test_scenario.cpp)
target_link_libraries(test_scenario PRIVATE wakesteer_sim_core wakesteer_common)
target_include_directories(test_scenario PRIVATE
  ${CMAKE_CURRENT_LIST_DIR}/../../simulator/core   # scenario.hpp
  ${CMAKE_CURRENT_LIST_DIR}/../common)             # test_check.h
wakesteer_strict(test_scenario)
# The test writes its temporary CSV files to the system temp directory and removes them.
add_test(NAME sim_scenario COMMAND test_scenario WORKING_DIRECTORY ${CMAKE_CURRENT_BINARY_DIR})
