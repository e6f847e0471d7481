hida_add_test(perception_tests
  SOURCES test_eval.cpp test_cluster.cpp test_preprocess.cpp test_readers.cpp test_oracle.cpp test_network.cpp
  LIBS hida::perception
  LABELS perception
  TIMEOUT 120)
if(HIDA_BUILD_FUZZERS)
  hida_add_fuzzer(perception_readers SOURCES ${CMAKE_CURRENT_SOURCE_DIR}/../fuzz/perception_readers.cpp
                  LIBS hida::perception)
endif()
