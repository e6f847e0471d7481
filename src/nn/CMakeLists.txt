# zlib: the CRC-32 of the members of the .npz files `hida net` writes.
pkg_check_modules(HIDA_NN_DEPS REQUIRED IMPORTED_TARGET zlib)

hida_add_module(nn
  SOURCES kernels.cpp engine.cpp safetensors.cpp network.cpp model.cpp npz.cpp
  PUBLIC_LIBS hida::core Eigen3::Eigen
  PRIVATE_LIBS nlohmann_json::nlohmann_json Threads::Threads PkgConfig::HIDA_NN_DEPS)

hida_add_command(net SOURCES net_command.cpp LIBS hida::nn)

# The ~150k-point room comes from the simulator.
hida_add_bench(engine SOURCES bench_engine.cpp LIBS hida::nn hida::sim ${CMAKE_DL_LIBS})
