hida_add_test(guidance_test SOURCES guidance_test.cpp LIBS hida::guidance LABELS guidance TIMEOUT 120)
