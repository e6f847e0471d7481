find_package(PNG REQUIRED)  # the top-view test decodes the PNG it wrote
hida_add_test(test_guidance SOURCES test_guidance.cpp LIBS hida::guidance hida::wording hida_guidance_synthetic PNG::PNG LABELS guidance TIMEOUT 120)
# With the simulator: guidance on generated rooms against their ground-truth boxes.
hida_add_test(test_guidance_sim SOURCES test_guidance_sim.cpp LIBS hida::guidance hida::wording hida_guidance_synthetic hida::sim LABELS guidance TIMEOUT 120)
# `hida guide` itself: options, errors, output.
hida_add_test(test_guide_command SOURCES test_guide_command.cpp LIBS hida::guidance hida::wording hida_guidance_synthetic hida_cmd_guide LABELS guidance TIMEOUT 60)
hida_add_fuzzer(guidance_request SOURCES ${HIDA_SOURCE_DIR}/tests/fuzz/guidance_request.cpp LIBS hida::guidance hida::wording hida_guidance_synthetic)
