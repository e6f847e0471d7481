hida_add_test(test_daemon_parts
  SOURCES test_scan_store.cpp test_control.cpp
  LIBS hida::daemon
  LABELS daemon threads)
