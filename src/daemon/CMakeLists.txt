pkg_check_modules(SYSTEMD REQUIRED IMPORTED_TARGET libsystemd)
# The daemon's own parts (scan store, control socket, systemd notification) stand alone, so their
# tests and hidactl do not pull in every module; run_daemon() lives in hida_daemon_runtime, which
# wires all of them.
hida_add_module(daemon
  SOURCES scan_store.cpp control_socket.cpp notify.cpp settings.cpp
  PUBLIC_LIBS hida::core
  PRIVATE_LIBS PkgConfig::SYSTEMD)
add_library(hida_daemon_runtime STATIC daemon.cpp allocator.cpp answers.cpp beacon.cpp audio_io.cpp
  tracking_thread.cpp raw_recording.cpp perception_worker.cpp scan_archive.cpp control_protocol.cpp
  preferences.cpp)
hida_warnings(hida_daemon_runtime)
target_include_directories(hida_daemon_runtime PRIVATE ${HIDA_SOURCE_DIR}/src)
target_link_libraries(hida_daemon_runtime PUBLIC hida_daemon
  PRIVATE nlohmann_json::nlohmann_json hida::config hida::sensor hida::tracking hida::nn hida::perception hida::guidance hida::wording hida::voice)
hida_add_bench(daemon SOURCES bench_daemon.cpp LIBS hida::sim hida::voice)
