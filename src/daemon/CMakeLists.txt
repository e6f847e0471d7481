pkg_check_modules(SYSTEMD REQUIRED IMPORTED_TARGET libsystemd)
hida_add_module(daemon
  SOURCES scan_store.cpp control_socket.cpp notify.cpp daemon.cpp
  PUBLIC_LIBS hida::core
  PRIVATE_LIBS PkgConfig::SYSTEMD nlohmann_json::nlohmann_json
               hida::sensor hida::tracking hida::nn hida::perception hida::guidance hida::voice)
target_compile_definitions(hida_daemon PRIVATE HIDA_DATA_DIR="${CMAKE_INSTALL_FULL_DATADIR}/hida")
