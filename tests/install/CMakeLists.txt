# find_package(libwake) from an installed tree (a user's view of the exported package). The consumer
# must exit 0 and print PyWake 2.6.20's farm power for its case (pywake_row3_niayifar_jimenez.json:
# yaw 20/10/0, wd 270, TI 0.07), to round-off: libwake matches that fixture to 1e-13 relative.
set(LIBWAKE_INSTALL_EXPECTED_FARM_POWER_W 10694386.491606597)
set(LIBWAKE_INSTALL_RTOL 1e-12)
add_test(NAME libwake_install_find_package
  COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/check_install.sh ${PROJECT_BINARY_DIR}
          ${CMAKE_CURRENT_SOURCE_DIR} ${CMAKE_CURRENT_BINARY_DIR}/work ${WAKESTEER_SANITIZE}
          ${LIBWAKE_INSTALL_EXPECTED_FARM_POWER_W} ${LIBWAKE_INSTALL_RTOL})
# The check itself: the same consumer against a farm power 0.1 % off must fail, naming the mismatch.
add_test(NAME libwake_install_rejects_a_wrong_power
  COMMAND bash -c "out=$(bash \"$@\" 2>&1); rc=$?; echo \"$out\"; [ $rc -ne 0 ] && grep -q 'differs from the expected' <<<\"$out\""
          bash ${CMAKE_CURRENT_SOURCE_DIR}/check_install.sh ${PROJECT_BINARY_DIR}
          ${CMAKE_CURRENT_SOURCE_DIR} ${CMAKE_CURRENT_BINARY_DIR}/work-wrong ${WAKESTEER_SANITIZE}
          10705080.878098203 ${LIBWAKE_INSTALL_RTOL})
