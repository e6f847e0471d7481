# config: config/hida.yaml as the composition of every module's settings section.
hida_add_module(config
  SOURCES config.cpp
  PUBLIC_LIBS hida::core hida::sensor hida::tracking hida::perception hida::guidance hida::voice hida::daemon)
