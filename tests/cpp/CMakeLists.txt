# Unit tests of the bottom layer's C interfaces (C99): libwake's, and common/'s angle helpers and
# message signatures.
add_executable(test_libwake_api test_libwake_api.c)
target_link_libraries(test_libwake_api PRIVATE libwake m)
wakesteer_strict(test_libwake_api)
add_test(NAME libwake_api COMMAND test_libwake_api WORKING_DIRECTORY ${CMAKE_CURRENT_BINARY_DIR})

if(NOT WAKESTEER_SANITIZE)
  add_executable(test_libwake_noalloc test_libwake_noalloc.c)
  target_link_libraries(test_libwake_noalloc PRIVATE libwake m)
  wakesteer_strict(test_libwake_noalloc)
  add_test(NAME libwake_no_allocation_in_evaluation COMMAND test_libwake_noalloc)
endif()

add_executable(test_angles test_angles.c)
target_link_libraries(test_angles PRIVATE wakesteer_common m)
set_target_properties(test_angles PROPERTIES C_STANDARD 99 C_STANDARD_REQUIRED ON C_EXTENSIONS OFF)
wakesteer_strict(test_angles)
add_test(NAME common_angles COMMAND test_angles)

if(NOT WAKESTEER_SANITIZE)  # it interposes the allocator
  add_executable(test_signing test_signing.c)
  target_link_libraries(test_signing PRIVATE wakesteer_signing)
  wakesteer_strict(test_signing)
  add_test(NAME common_signing COMMAND test_signing)
endif()
