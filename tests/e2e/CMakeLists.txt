# End-to-end: the daemon through a whole replayed wear cycle, and its fault handling.
if(TARGET hidad)
  hida_add_test(test_e2e_daemon
    SOURCES test_daemon_replay.cpp test_daemon_faults.cpp
    LIBS hida::daemon hida::guidance nlohmann_json::nlohmann_json
    LABELS e2e daemon
    TIMEOUT 900)
  # The recording the daemon replays is test data, not code under test (the simulator has its own
  # tests): a sanitizer build may take it from a Release `hida`, which renders it 10x faster.
  set(HIDA_E2E_RECORDER "" CACHE FILEPATH "hida executable that makes the e2e recording (default: this build's)")
  if(HIDA_E2E_RECORDER)
    set(_recorder "${HIDA_E2E_RECORDER}")
  else()
    set(_recorder "$<TARGET_FILE:hida>")
  endif()
  target_compile_definitions(test_e2e_daemon PRIVATE
    HIDA_RECORDER_EXE="${_recorder}" HIDAD_EXE="$<TARGET_FILE:hidad>" HIDACTL_EXE="$<TARGET_FILE:hidactl>")
  add_dependencies(test_e2e_daemon hida hidad hidactl)
endif()
