hida_add_test(test_sim SOURCES test_sim.cpp test_furniture.cpp LIBS hida::sim LABELS sim TIMEOUT 120)
# The command-line tests run the built `hida` tool.
target_compile_definitions(test_sim PRIVATE HIDA_EXE="$<TARGET_FILE:hida>")
add_dependencies(test_sim hida)

# The NYU40 labels of Sweet Home 3D's models (src/sim/furniture_labels.inc) are what the
# labelling script makes of today's catalogues and ScanNet's label table; skipped (77) without
# the shared ScanNet data.
add_test(NAME sim.FurnitureLabelsMatchTheCatalogues
         COMMAND /usr/bin/python3 ${HIDA_SOURCE_DIR}/models/tools/label_furniture.py --check
                 --tsv ${HIDA_SHARED_DIR}/data/scannet_scene0000/meta/scannetv2-labels.combined.tsv)
set_tests_properties(sim.FurnitureLabelsMatchTheCatalogues PROPERTIES SKIP_RETURN_CODE 77 LABELS sim)

hida_add_fuzzer(sim_furniture SOURCES ${HIDA_SOURCE_DIR}/tests/fuzz/sim_furniture.cpp LIBS hida::sim)
