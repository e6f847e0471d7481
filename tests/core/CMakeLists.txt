hida_add_test(test_core
  SOURCES test_geometry.cpp test_io.cpp test_cli.cpp test_command_lines.cpp
  LIBS hida::core
  LABELS core)
target_compile_definitions(test_core PRIVATE HIDA_EXE="$<TARGET_FILE:hida>"
  HIDAD_EXE="$<TARGET_FILE:hidad>" HIDACTL_EXE="$<TARGET_FILE:hidactl>")
add_dependencies(test_core hida hidad hidactl)

hida_add_test(test_core_threads
  SOURCES test_bounded_queue.cpp test_log.cpp
  LIBS hida::core
  LABELS core threads)
