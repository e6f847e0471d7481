hida_add_test(test_daemon_parts
  SOURCES test_scan_store.cpp test_control.cpp
  LIBS hida::daemon
  LABELS daemon threads)

hida_add_test(test_systemd_unit SOURCES test_systemd_unit.cpp LIBS hida::core LABELS daemon)
target_compile_definitions(test_systemd_unit PRIVATE HIDAD_EXE="$<TARGET_FILE:hidad>")
add_dependencies(test_systemd_unit hidad)
hida_add_test(test_preferences SOURCES test_preferences.cpp LIBS hida_daemon_runtime hida::config LABELS daemon)
# The raw stream of a scan (its writer thread: also under ThreadSanitizer) and its place in the
# saved scans.
hida_add_test(test_daemon_raw SOURCES test_raw_recording.cpp
  LIBS hida_daemon_runtime hida::sensor nlohmann_json::nlohmann_json LABELS daemon threads)
hida_add_test(test_control_protocol SOURCES test_control_protocol.cpp LIBS hida_daemon_runtime LABELS daemon)
