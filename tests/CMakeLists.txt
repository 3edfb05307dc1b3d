# C/C++ unit tests (ctest). Python tests live in tests/python and are run by pytest.
set(WAKESTEER_TEST_DATA_DIR ${CMAKE_CURRENT_SOURCE_DIR}/data)
# tests/common: the assertion header the C tests share.
include_directories(${CMAKE_CURRENT_SOURCE_DIR}/common)
foreach(sub cpp lcm install simulator controller fuzz)
  if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/${sub}/CMakeLists.txt)
    add_subdirectory(${sub})
  endif()
endforeach()
