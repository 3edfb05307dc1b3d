# C/C++ unit tests (ctest). Python tests live in tests/python and are run by pytest.
set(WAKESTEER_TEST_DATA_DIR ${CMAKE_CURRENT_SOURCE_DIR}/data)
# tests/common: the assertion header the C tests share.
include_directories(${CMAKE_CURRENT_SOURCE_DIR}/common)
if(WAKESTEER_FIRMWARE_ONLY)
  set(_wakesteer_test_dirs cpp lcm controller firmware)
else()
  set(_wakesteer_test_dirs cpp lcm install simulator controller fuzz)
endif()
foreach(sub ${_wakesteer_test_dirs})
  if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/${sub}/CMakeLists.txt)
    add_subdirectory(${sub})
  endif()
endforeach()
