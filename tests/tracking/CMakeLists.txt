# Tracking on simulated spins (needs the simulator) and on the shared real frames.
hida_add_test(test_tracking
  SOURCES test_tracking.cpp
  LIBS hida::tracking hida::sim hida::sensor
  LABELS tracking
  TIMEOUT 300)
