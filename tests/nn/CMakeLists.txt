hida_add_test(test_nn
  SOURCES test_ops.cpp test_safetensors.cpp test_network.cpp
  LIBS hida::nn
  LABELS nn
  TIMEOUT 120)

# `hida net` end to end (needs the hida tool, so it is its own executable).
hida_add_test(test_nn_command
  SOURCES test_net_command.cpp
  LIBS hida::nn
  LABELS nn
  TIMEOUT 120)
target_compile_definitions(test_nn_command PRIVATE HIDA_EXE="$<TARGET_FILE:hida>")
add_dependencies(test_nn_command hida)
