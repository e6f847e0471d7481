add_executable(hidactl main.cpp)
hida_warnings(hidactl)
target_link_libraries(hidactl PRIVATE hida::daemon CLI11::CLI11)
install(TARGETS hidactl RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
