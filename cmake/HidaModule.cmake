# Helpers shared by every module's CMakeLists.txt.

# hida_warnings(<target>): the warnings every HIDA target compiles with; errors with HIDA_WERROR.
# -Wno-psabi: GCC's note that std::pair/Eigen argument passing changed ABI in GCC 10 (nothing
# here crosses a library boundary compiled by an older GCC). -Wno-restrict: GCC 12 at -O3 reports
# overlapping memcpy inside libstdc++'s own `"literal" + std::string` (GCC bug 105329), in code
# that has no overlap.
function(hida_warnings target)
  target_compile_options(${target} PRIVATE -Wall -Wextra -Wno-psabi
                         $<$<CXX_COMPILER_ID:GNU>:-Wno-restrict> $<$<BOOL:${HIDA_WERROR}>:-Werror>)
endfunction()

# hida_add_module(<name> SOURCES ... [PUBLIC_LIBS ...] [PRIVATE_LIBS ...])
# Defines static library hida_<name>, public include dir include/, alias hida::<name>.
function(hida_add_module name)
  cmake_parse_arguments(A "" "" "SOURCES;PUBLIC_LIBS;PRIVATE_LIBS" ${ARGN})
  add_library(hida_${name} STATIC ${A_SOURCES})
  add_library(hida::${name} ALIAS hida_${name})
  hida_warnings(hida_${name})
  target_include_directories(hida_${name} PUBLIC ${HIDA_SOURCE_DIR}/include
                                          PRIVATE ${HIDA_SOURCE_DIR}/src)
  target_link_libraries(hida_${name} PUBLIC ${A_PUBLIC_LIBS} PRIVATE ${A_PRIVATE_LIBS})
endfunction()

# hida_add_command(<name> SOURCES ... LIBS ...)
# Adds `hida <name>` to the offline tool. The sources define
#   const hida::cli::Command hida_command_<name> = {...};
# The registry in src/apps/hida is generated from every command registered this way.
function(hida_add_command name)
  cmake_parse_arguments(A "" "" "SOURCES;LIBS" ${ARGN})
  add_library(hida_cmd_${name} OBJECT ${A_SOURCES})
  hida_warnings(hida_cmd_${name})
  target_include_directories(hida_cmd_${name} PRIVATE ${HIDA_SOURCE_DIR}/src)
  target_link_libraries(hida_cmd_${name} PUBLIC hida::core CLI11::CLI11 ${A_LIBS})
  set_property(GLOBAL APPEND PROPERTY HIDA_COMMANDS ${name})
endfunction()

# hida_add_test(<name> SOURCES ... LIBS ... [LABELS ...] [TIMEOUT s])
# One GoogleTest executable, registered with CTest per test case. Tests find the shared data
# through the HIDA_SHARED_DIR compile definition and write under the build tree.
function(hida_add_test name)
  cmake_parse_arguments(A "" "TIMEOUT" "SOURCES;LIBS;LABELS" ${ARGN})
  add_executable(${name} ${A_SOURCES})
  hida_warnings(${name})
  target_link_libraries(${name} PRIVATE ${A_LIBS} GTest::gtest GTest::gtest_main GTest::gmock)
  target_include_directories(${name} PRIVATE ${HIDA_SOURCE_DIR}/src ${HIDA_SOURCE_DIR}/tests)
  target_compile_definitions(${name} PRIVATE
    HIDA_SHARED_DIR="${HIDA_SHARED_DIR}" HIDA_SOURCE_DIR="${HIDA_SOURCE_DIR}"
    HIDA_TEST_TMP="${CMAKE_BINARY_DIR}/test-tmp/${name}")
  if(NOT A_TIMEOUT)
    set(A_TIMEOUT 300)
  endif()
  if(HIDA_SANITIZE)
    # The sanitizers make the Eigen-heavy tests (tracking, the simulator) 5-10x slower.
    math(EXPR A_TIMEOUT "${A_TIMEOUT} * 6")
  endif()
  gtest_discover_tests(${name} DISCOVERY_TIMEOUT 60 PROPERTIES TIMEOUT ${A_TIMEOUT})
  # Labels are set by a script run after discovery: gtest_discover_tests flattens list-valued
  # PROPERTIES, so "LABELS sensor threads" passed through it keeps only the first label.
  set(_labels_script ${CMAKE_CURRENT_BINARY_DIR}/${name}_labels.cmake)
  file(WRITE ${_labels_script}
    "foreach(t IN LISTS ${name}_TESTS)\n  set_tests_properties(\"\${t}\" PROPERTIES LABELS \"${A_LABELS}\")\nendforeach()\n")
  set_property(DIRECTORY APPEND PROPERTY TEST_INCLUDE_FILES ${_labels_script})
endfunction()

# hida_add_bench(<area> SOURCES ... LIBS ...)
# Adds `hida bench <area>`. The sources define
#   const hida::cli::Command hida_bench_<area> = {"<area>", "<summary>", &run};
function(hida_add_bench area)
  cmake_parse_arguments(A "" "" "SOURCES;LIBS" ${ARGN})
  add_library(hida_bench_${area} OBJECT ${A_SOURCES})
  hida_warnings(hida_bench_${area})
  target_include_directories(hida_bench_${area} PRIVATE ${HIDA_SOURCE_DIR}/src)
  target_link_libraries(hida_bench_${area} PUBLIC hida::core CLI11::CLI11 ${A_LIBS})
  target_compile_definitions(hida_bench_${area} PRIVATE
    HIDA_SHARED_DIR="${HIDA_SHARED_DIR}" HIDA_SOURCE_DIR="${HIDA_SOURCE_DIR}")
  set_property(GLOBAL APPEND PROPERTY HIDA_BENCHES ${area})
endfunction()

# hida_add_fuzzer(<name> SOURCES ... LIBS ...)
# A libFuzzer target `fuzz_<name>` (only when HIDA_BUILD_FUZZERS is ON, which needs clang).
# scripts/fuzz.sh builds every fuzz_* target and runs each for a few seconds.
function(hida_add_fuzzer name)
  if(NOT HIDA_BUILD_FUZZERS)
    return()
  endif()
  cmake_parse_arguments(A "" "" "SOURCES;LIBS" ${ARGN})
  add_executable(fuzz_${name} ${A_SOURCES})
  hida_warnings(fuzz_${name})
  target_link_libraries(fuzz_${name} PRIVATE ${A_LIBS})
  target_include_directories(fuzz_${name} PRIVATE ${HIDA_SOURCE_DIR}/src ${HIDA_SOURCE_DIR}/tests)
  target_link_options(fuzz_${name} PRIVATE -fsanitize=fuzzer)
endfunction()
