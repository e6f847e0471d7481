hida_add_test(test_core
  SOURCES test_config.cpp test_geometry.cpp test_io.cpp test_cli.cpp
  LIBS hida::core
  LABELS core)
target_compile_definitions(test_core PRIVATE HIDA_EXE="$<TARGET_FILE:hida>")
add_dependencies(test_core hida)

hida_add_test(test_core_threads
  SOURCES test_bounded_queue.cpp
  LIBS hida::core
  LABELS core threads)
