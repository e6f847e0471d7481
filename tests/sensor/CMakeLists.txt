hida_add_test(test_sensor
  SOURCES test_ring.cpp test_tum.cpp
  LIBS hida::sensor
  LABELS sensor)

# The ring stress test alone, so CI can run the `threads` label under ThreadSanitizer.
hida_add_test(test_sensor_threads
  SOURCES test_ring_stress.cpp
  LIBS hida::sensor
  LABELS sensor threads)
