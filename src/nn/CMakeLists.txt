hida_add_module(nn
  SOURCES kernels.cpp engine.cpp safetensors.cpp network.cpp model.cpp npz.cpp
  PUBLIC_LIBS hida::core Eigen3::Eigen
  PRIVATE_LIBS nlohmann_json::nlohmann_json Threads::Threads)

hida_add_command(net SOURCES net_command.cpp LIBS hida::nn)

# The ~150k-point room comes from the simulator when it is part of the build.
set(_bench_libs hida::nn ${CMAKE_DL_LIBS})
if(TARGET hida_sim)
  list(APPEND _bench_libs hida::sim)
endif()
hida_add_bench(engine SOURCES bench_engine.cpp LIBS ${_bench_libs})
if(TARGET hida_sim)
  target_compile_definitions(hida_bench_engine PRIVATE HIDA_NN_BENCH_SIM)
endif()
