hida_add_test(test_nn
  SOURCES test_ops.cpp test_safetensors.cpp test_network.cpp
  LIBS hida::nn
  LABELS nn
  TIMEOUT 120)

# `hida net` end to end (needs the hida tool, so it is its own executable).
pkg_check_modules(HIDA_NN_TEST_DEPS REQUIRED IMPORTED_TARGET zlib)
hida_add_test(test_nn_command
  SOURCES test_net_command.cpp
  LIBS hida::nn PkgConfig::HIDA_NN_TEST_DEPS
  LABELS nn
  TIMEOUT 120)
target_compile_definitions(test_nn_command PRIVATE HIDA_EXE="$<TARGET_FILE:hida>")
add_dependencies(test_nn_command hida)

# The engine against the pure-PyTorch reference on the full ScanNet room, including a
# PointGroup checkpoint in the legacy torch format through models/convert.py. Needs Debian's
# python3-torch; skipped (exit 77) without it or without the shared data.
add_test(NAME nn_full_scene_vs_reference
  COMMAND /usr/bin/python3 ${HIDA_SOURCE_DIR}/tests/nn/check_full_scene.py $<TARGET_FILE:hida>
          ${CMAKE_BINARY_DIR}/test-tmp/nn_full_scene
          ${HIDA_SHARED_DIR}/data/scannet_scene0000/scene0000_00/scene0000_00_vert_all.npy)
set_tests_properties(nn_full_scene_vs_reference PROPERTIES LABELS nn TIMEOUT 240 SKIP_RETURN_CODE 77)

hida_add_fuzzer(nn_weights SOURCES ${HIDA_SOURCE_DIR}/tests/fuzz/nn_weights.cpp LIBS hida::nn)

# The training convolutions (models/fastconv.py: gather-GEMM, input gradient through the
# transposed rulebook) against the reference, outputs and every parameter gradient, in float64.
add_test(NAME nn_training_convs_vs_reference
  COMMAND /usr/bin/python3 ${HIDA_SOURCE_DIR}/tests/nn/check_training_convs.py)
set_tests_properties(nn_training_convs_vs_reference PROPERTIES LABELS nn TIMEOUT 120 SKIP_RETURN_CODE 77)
