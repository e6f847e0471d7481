add_executable(hidad main.cpp)
hida_warnings(hidad)
target_link_libraries(hidad PRIVATE hida_daemon_runtime CLI11::CLI11)
install(TARGETS hidad RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
