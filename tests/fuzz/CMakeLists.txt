# Fuzz targets of the core parsers; modules register their own with hida_add_fuzzer().
hida_add_fuzzer(ply SOURCES core_ply.cpp LIBS hida::core)
hida_add_fuzzer(config SOURCES core_config.cpp LIBS hida::config)
hida_add_fuzzer(tum_trajectory SOURCES core_tum_trajectory.cpp LIBS hida::core)
