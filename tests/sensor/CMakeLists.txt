# The bag fixture writer compresses with liblz4 / libbz2 itself; the fake camera seals its D400
# calibration table with zlib's CRC-32.
pkg_check_modules(HIDA_SENSOR_TEST_DEPS REQUIRED IMPORTED_TARGET liblz4 zlib)
find_package(BZip2 REQUIRED)

hida_add_test(test_sensor
  SOURCES test_ring.cpp test_tum.cpp test_bag.cpp test_sens.cpp test_live.cpp
  LIBS hida::sensor PkgConfig::HIDA_SENSOR_TEST_DEPS BZip2::BZip2
  LABELS sensor)

# The ring stress test alone, so CI can run the `threads` label under ThreadSanitizer.
hida_add_test(test_sensor_threads
  SOURCES test_ring_stress.cpp test_thread_faults.cpp test_usb.cpp
  LIBS hida::sensor
  LABELS sensor threads)

# libFuzzer targets of the sensor parsers (HIDA_BUILD_FUZZERS=ON with clang; scripts/fuzz.sh).
foreach(f sensor_bag sensor_sens sensor_image sensor_tum sensor_usb_port)
  hida_add_fuzzer(${f} SOURCES ${HIDA_SOURCE_DIR}/tests/fuzz/${f}.cpp LIBS hida::sensor)
endforeach()
hida_add_fuzzer(sensor_calibration SOURCES ${HIDA_SOURCE_DIR}/tests/fuzz/sensor_calibration.cpp
  LIBS hida::sensor PkgConfig::HIDA_SENSOR_TEST_DEPS)

# Contract with the simulator's recordings.
hida_add_test(test_sensor_sim SOURCES test_sim_replay.cpp LIBS hida::sensor hida::sim LABELS sensor)
