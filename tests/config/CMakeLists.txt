hida_add_test(test_config SOURCES test_config.cpp LIBS hida::config hida::wording LABELS core)
