find_package(PkgConfig REQUIRED)
pkg_check_modules(LIBZIP REQUIRED IMPORTED_TARGET libzip)

hida_add_module(sim
  SOURCES geometry.cpp furniture.cpp designs.cpp room.cpp room_shell.cpp room_surface.cpp render.cpp trajectory.cpp sim.cpp
  PUBLIC_LIBS hida::core Eigen3::Eigen
  PRIVATE_LIBS hida::sensor nlohmann_json::nlohmann_json Threads::Threads PkgConfig::LIBZIP)

hida_add_command(sim SOURCES sim_command.cpp LIBS hida::sim)
hida_add_bench(sim SOURCES bench_sim.cpp LIBS hida::sim)
