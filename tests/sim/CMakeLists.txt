hida_add_test(test_sim SOURCES test_sim.cpp LIBS hida::sim LABELS sim TIMEOUT 120)
# The command-line tests run the built `hida` tool.
target_compile_definitions(test_sim PRIVATE HIDA_EXE="$<TARGET_FILE:hida>")
add_dependencies(test_sim hida)
