pkg_check_modules(HIDA_SENSOR_DEPS REQUIRED IMPORTED_TARGET libpng liblz4 zlib libusb-1.0)
find_package(BZip2 REQUIRED)
find_package(JPEG REQUIRED)

hida_add_module(sensor
  SOURCES ring.cpp sensor_thread.cpp source.cpp bytes.cpp image_codec.cpp tum_source.cpp
          rosbag.cpp bag_source.cpp sens.cpp v4l2.cpp hwm.cpp iio.cpp usb.cpp tum_writer.cpp
          record.cpp
  PUBLIC_LIBS hida::core Threads::Threads
  PRIVATE_LIBS PkgConfig::HIDA_SENSOR_DEPS BZip2::BZip2 JPEG::JPEG nlohmann_json::nlohmann_json)

hida_add_command(replay SOURCES replay_command.cpp LIBS hida::sensor)
hida_add_command(devices SOURCES devices_command.cpp LIBS hida::sensor)
hida_add_command(record SOURCES record_command.cpp LIBS hida::sensor)
hida_add_bench(sensor SOURCES bench_sensor.cpp LIBS hida::sensor)
