# End-to-end: the daemon through a whole replayed wear cycle, and its fault handling.
hida_add_test(test_e2e_daemon
  SOURCES test_daemon_replay.cpp test_daemon_faults.cpp
  LIBS hida::daemon hida::guidance hida::wording hida::voice nlohmann_json::nlohmann_json
  LABELS e2e daemon
  TIMEOUT 900)
target_compile_definitions(test_e2e_daemon PRIVATE
  HIDA_EXE="$<TARGET_FILE:hida>" HIDAD_EXE="$<TARGET_FILE:hidad>" HIDACTL_EXE="$<TARGET_FILE:hidactl>")
add_dependencies(test_e2e_daemon hida hidad hidactl)

# The .deb: made by cpack, unpacked into a scratch root, its tools and man pages run from there.
add_test(NAME Package.InstallsIntoAScratchRootAndItsToolsRun
  COMMAND bash ${HIDA_SOURCE_DIR}/tests/e2e/check_package.sh ${CMAKE_BINARY_DIR} ${CMAKE_BINARY_DIR}/test-tmp/package)
set_tests_properties(Package.InstallsIntoAScratchRootAndItsToolsRun PROPERTIES LABELS "e2e;package" TIMEOUT 600)
