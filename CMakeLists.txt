cmake_minimum_required(VERSION 3.25)
project(hida VERSION 0.1.0 LANGUAGES C CXX)

# HIDA: an assistive 3D scene-understanding daemon for a belt-worn depth camera.
# One static library per module (src/<module>), executables on top (src/apps). Modules are
# discovered, so adding one means adding src/<module>/CMakeLists.txt and nothing else here.

# The package (cpack -G DEB) installs under /usr, and its configuration under /etc (GNUInstallDirs
# puts SYSCONFDIR there for the /usr prefix): the default, so that a plain configure builds it.
if(CMAKE_INSTALL_PREFIX_INITIALIZED_TO_DEFAULT)
  set(CMAKE_INSTALL_PREFIX /usr CACHE PATH "install prefix" FORCE)
endif()

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_POSITION_INDEPENDENT_CODE ON)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
if(NOT CMAKE_BUILD_TYPE)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "" FORCE)
endif()

option(HIDA_BUILD_TESTS "Build the GoogleTest suite" ON)
option(HIDA_BUILD_FUZZERS "Build libFuzzer targets (needs clang)" OFF)
set(HIDA_SANITIZE "" CACHE STRING "Sanitizers to build with: '', 'address;undefined' or 'thread'")

find_program(CCACHE_PROGRAM ccache)
if(CCACHE_PROGRAM)
  set(CMAKE_C_COMPILER_LAUNCHER ${CCACHE_PROGRAM})
  set(CMAKE_CXX_COMPILER_LAUNCHER ${CCACHE_PROGRAM})
endif()

# Portable code only: hot loops pick AVX2/AVX-512 at run time (function-level target attributes),
# so nothing here may add -march=native. Warnings are set per target (hida_warnings()), so that
# they apply to HIDA's code and not to what a find_package() brings in.
option(HIDA_WERROR "Treat warnings as errors (CI's Release build)" OFF)
if(HIDA_BUILD_FUZZERS)
  # Coverage instrumentation everywhere; fuzz executables add -fsanitize=fuzzer at link time.
  add_compile_options(-fsanitize=fuzzer-no-link,address,undefined -fno-omit-frame-pointer -g)
  add_link_options(-fsanitize=address,undefined)
endif()
if(HIDA_SANITIZE)
  string(REPLACE ";" "," _san "${HIDA_SANITIZE}")
  add_compile_options(-fsanitize=${_san} -fno-omit-frame-pointer -g)
  add_link_options(-fsanitize=${_san})
endif()

list(APPEND CMAKE_MODULE_PATH ${CMAKE_CURRENT_SOURCE_DIR}/cmake)
include(GNUInstallDirs)

find_package(Threads REQUIRED)
find_package(Eigen3 3.4 REQUIRED NO_MODULE)
find_package(yaml-cpp REQUIRED)
find_package(nlohmann_json REQUIRED)
find_package(CLI11 REQUIRED)
find_package(PkgConfig REQUIRED)

# Absolute path of the shared data folder (tests and benchmarks read it, never copy it).
get_filename_component(HIDA_SHARED_DIR "${CMAKE_CURRENT_SOURCE_DIR}/../shared" ABSOLUTE)
set(HIDA_SOURCE_DIR "${CMAKE_CURRENT_SOURCE_DIR}")

include(HidaModule)

if(HIDA_BUILD_TESTS)
  enable_testing()
  find_package(GTest REQUIRED)
  include(GoogleTest)
endif()

set(HIDA_MODULES core sim sensor tracking nn perception guidance wording voice daemon config)
foreach(m IN LISTS HIDA_MODULES)
  add_subdirectory(src/${m})
endforeach()
add_subdirectory(src/apps)

if(HIDA_BUILD_TESTS)
  add_subdirectory(tests)
endif()

# With CMAKE_INSTALL_PREFIX=/usr (the .deb) the configuration lands in /etc/hida.
install(FILES config/hida.yaml DESTINATION ${CMAKE_INSTALL_FULL_SYSCONFDIR}/hida)
install(DIRECTORY models/ DESTINATION ${CMAKE_INSTALL_DATADIR}/hida/models
        FILES_MATCHING PATTERN "*.safetensors" PATTERN "*.md")

# systemd unit, sysusers entry and udev rule, at the paths Debian's systemd and udev read.
install(FILES systemd/hida.service DESTINATION lib/systemd/system)
install(FILES systemd/hida.sysusers DESTINATION lib/sysusers.d RENAME hida.conf)
install(FILES systemd/99-hida-realsense.rules systemd/99-hida-button.rules DESTINATION lib/udev/rules.d)
install(FILES README.md systemd/debian/copyright DESTINATION ${CMAKE_INSTALL_DOCDIR})
install(FILES docs/man/hida.1 docs/man/hidactl.1 DESTINATION ${CMAKE_INSTALL_MANDIR}/man1)
install(FILES docs/man/hidad.8 DESTINATION ${CMAKE_INSTALL_MANDIR}/man8)

# `cpack -G DEB` in the build folder makes hida_<version>_<arch>.deb.
set(CPACK_GENERATOR DEB)
set(CPACK_PACKAGE_NAME hida)
# Who answers for the package: set it when building one to hand out (-DHIDA_MAINTAINER=...).
set(HIDA_MAINTAINER "HIDA developers <hida@localhost>" CACHE STRING "the .deb's Maintainer field")
set(CPACK_PACKAGE_CONTACT "${HIDA_MAINTAINER}")
set(CPACK_PACKAGE_DESCRIPTION_SUMMARY "Wearable assistive 3D scene understanding: depth camera in, speech out")
set(CPACK_DEBIAN_PACKAGE_SHLIBDEPS ON)
# espeak-ng: hidad runs its program for every utterance (voice/speech.cpp).
set(CPACK_DEBIAN_PACKAGE_DEPENDS "espeak-ng, espeak-ng-data, pocketsphinx-en-us")
set(CPACK_DEBIAN_PACKAGE_SECTION misc)
set(CPACK_DEBIAN_FILE_NAME DEB-DEFAULT)
set(CPACK_PACKAGING_INSTALL_PREFIX /usr)
set(CPACK_DEBIAN_PACKAGE_CONTROL_EXTRA
  ${CMAKE_CURRENT_SOURCE_DIR}/systemd/debian/postinst ${CMAKE_CURRENT_SOURCE_DIR}/systemd/debian/prerm
  ${CMAKE_CURRENT_SOURCE_DIR}/systemd/debian/postrm ${CMAKE_CURRENT_SOURCE_DIR}/systemd/debian/conffiles)
include(CPack)
