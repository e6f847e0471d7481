# log.cpp writes to the journal itself under systemd (sd_journal_sendv), as the daemon module
# notifies it (sd_notify).
pkg_check_modules(SYSTEMD REQUIRED IMPORTED_TARGET libsystemd)
hida_add_module(core
  SOURCES error.cpp log.cpp cli.cpp intrinsics.cpp frame.cpp pose.cpp point_cloud.cpp ply.cpp
          labels.cpp instance.cpp files.cpp settings.cpp
  PUBLIC_LIBS Eigen3::Eigen Threads::Threads nlohmann_json::nlohmann_json  # json_text.hpp
  PRIVATE_LIBS yaml-cpp CLI11::CLI11 PkgConfig::SYSTEMD)
target_compile_definitions(hida_core PRIVATE HIDA_VERSION="${PROJECT_VERSION}")
# Where an installed hida finds its model (resolve_data_path).
include(GNUInstallDirs)
target_compile_definitions(hida_core PRIVATE HIDA_DATA_DIR="${CMAKE_INSTALL_FULL_DATADIR}/hida")
