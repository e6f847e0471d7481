# `hida`: the offline tool. Its subcommands are contributed by the modules through
# hida_add_command(); this file generates the table that main() dispatches on.
get_property(_cmds GLOBAL PROPERTY HIDA_COMMANDS)
list(SORT _cmds)
set(_decls "")
set(_table "")
set(_objs "")
foreach(c IN LISTS _cmds)
  string(APPEND _decls "extern const hida::cli::Command hida_command_${c};\n")
  string(APPEND _table "    &hida_command_${c},\n")
  list(APPEND _objs hida_cmd_${c})
endforeach()
configure_file(hida/commands.inc.in ${CMAKE_CURRENT_BINARY_DIR}/hida_commands.inc @ONLY)

add_executable(hida hida/main.cpp)
target_include_directories(hida PRIVATE ${CMAKE_CURRENT_BINARY_DIR})
target_link_libraries(hida PRIVATE hida::core ${_objs})
install(TARGETS hida RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})

foreach(d hidad hidactl)
  if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/${d}/CMakeLists.txt)
    add_subdirectory(${d})
  endif()
endforeach()
