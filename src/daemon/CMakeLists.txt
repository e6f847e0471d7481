pkg_check_modules(SYSTEMD REQUIRED IMPORTED_TARGET libsystemd)
hida_add_module(daemon
  SOURCES scan_store.cpp control_socket.cpp notify.cpp
  PUBLIC_LIBS hida::core
  PRIVATE_LIBS PkgConfig::SYSTEMD)
