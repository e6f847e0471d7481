# voice: audio in/out (ALSA, files), wake word + command grammar (pocketsphinx), speech
# (the espeak-ng program, one process per utterance), the dialogue state machine, and `hida listen` / `hida say` / `hida bench voice`.
find_package(PkgConfig REQUIRED)
pkg_check_modules(ALSA REQUIRED IMPORTED_TARGET alsa)
pkg_check_modules(SNDFILE REQUIRED IMPORTED_TARGET sndfile)
pkg_check_modules(SPEEXDSP REQUIRED IMPORTED_TARGET speexdsp)

# Debian's pocketsphinx.pc names include directories that do not exist, so
# an IMPORTED_TARGET from it fails: build the interface target from the directories that do.
find_path(POCKETSPHINX_INCLUDE_DIR pocketsphinx.h PATH_SUFFIXES pocketsphinx REQUIRED)
find_path(SPHINXBASE_INCLUDE_DIR sphinxbase/cmd_ln.h PATHS /usr/include/${CMAKE_LIBRARY_ARCHITECTURE} REQUIRED)
find_library(POCKETSPHINX_LIBRARY pocketsphinx REQUIRED)
find_library(SPHINXBASE_LIBRARY sphinxbase REQUIRED)
add_library(hida_pocketsphinx INTERFACE)
target_include_directories(hida_pocketsphinx SYSTEM INTERFACE ${POCKETSPHINX_INCLUDE_DIR}
                           ${SPHINXBASE_INCLUDE_DIR} ${SPHINXBASE_INCLUDE_DIR}/sphinxbase)
target_link_libraries(hida_pocketsphinx INTERFACE ${POCKETSPHINX_LIBRARY} ${SPHINXBASE_LIBRARY})

# The library only to look voices up; synthesis runs the espeak-ng program (speech.cpp says why).
find_library(ESPEAK_NG_LIBRARY espeak-ng REQUIRED)

hida_add_module(voice
  SOURCES audio.cpp commands.cpp denoise.cpp echo.cpp recognizer.cpp speech.cpp alsa.cpp input.cpp dialogue.cpp settings.cpp
  PUBLIC_LIBS hida::core Threads::Threads
  PRIVATE_LIBS hida::wording hida_pocketsphinx PkgConfig::ALSA PkgConfig::SNDFILE PkgConfig::SPEEXDSP ${ESPEAK_NG_LIBRARY})

hida_add_command(listen SOURCES listen_command.cpp LIBS hida::voice hida::config)
hida_add_command(say SOURCES say_command.cpp LIBS hida::voice)
hida_add_bench(voice SOURCES bench_voice.cpp bench_voice_inputs.cpp LIBS hida::voice hida::config hida::wording)
