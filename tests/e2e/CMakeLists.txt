# End-to-end: the daemon through a whole replayed wear cycle, and its fault handling.
hida_add_test(test_e2e_daemon
  SOURCES test_daemon_replay.cpp test_daemon_faults.cpp
  LIBS hida::daemon hida::guidance hida::voice nlohmann_json::nlohmann_json
  LABELS e2e daemon
  TIMEOUT 900)
target_compile_definitions(test_e2e_daemon PRIVATE
  HIDA_EXE="$<TARGET_FILE:hida>" HIDAD_EXE="$<TARGET_FILE:hidad>" HIDACTL_EXE="$<TARGET_FILE:hidactl>")
add_dependencies(test_e2e_daemon hida hidad hidactl)
