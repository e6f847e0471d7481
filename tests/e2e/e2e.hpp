// Shared fixtures of the end-to-end tests: the bundled simulated recording and spoken script,
// made once per build tree, and helpers to run the binaries.
#pragma once

#include <gtest/gtest.h>

#include <cstdio>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <fcntl.h>
#include <sys/file.h>
#include <sys/wait.h>
#include <unistd.h>
#include <vector>

#include "hida/voice/voice.hpp"
#include "run_command.hpp"

namespace e2e {

namespace fs = std::filesystem;

inline std::string tmp(const std::string& name) {
  fs::create_directories(HIDA_TEST_TMP);
  return std::string(HIDA_TEST_TMP) + "/" + name;
}

// Runs `make` under an exclusive lock on `path`.lock: CTest runs the cases of this executable
// as parallel processes, and the first one makes the shared fixture while the others wait.
template <typename F>
void locked(const std::string& path, F make) {
  const int fd = ::open((path + ".lock").c_str(), O_CREAT | O_RDWR | O_CLOEXEC, 0644);
  ::flock(fd, LOCK_EX);
  make();
  ::flock(fd, LOCK_UN);
  ::close(fd);
}

// The default wear cycle's inputs: seed-7 office doorway spin and the spoken script (as in README).
inline const std::string& recording() {
  static const std::string dir = [] {
    const std::string d = tmp("seed7");
    locked(d, [&] {
      if (fs::exists(d)) return;
      fs::remove_all(d + ".partial");
      const CommandResult r =
          run_command(std::string(HIDA_EXE) + " sim --seed 7 --out " + d + ".partial");
      if (r.code != 0) ADD_FAILURE() << r.output;
      else fs::rename(d + ".partial", d);
    });
    return d;
  }();
  return dir;
}

inline const std::string& spoken_script() {
  static const std::string wav = [] {
    const std::string w = tmp("script.wav");
    locked(w, [&] {
      // Made again when the script has changed since (the build tree outlives a checkout).
      const fs::path script = HIDA_SOURCE_DIR "/scripts/make_spoken_script.sh";
      if (fs::exists(w) && fs::last_write_time(w) >= fs::last_write_time(script)) return;
      const CommandResult r =
          run_command("bash " HIDA_SOURCE_DIR "/scripts/make_spoken_script.sh " + w + ".tmp.wav '" +
                      hida::voice::Settings{}.wake_phrase + "' && mv " + w + ".tmp.wav " + w);
      if (r.code != 0) ADD_FAILURE() << r.output;
    });
    return w;
  }();
  return wav;
}

struct Utterance {
  double t = 0;
  std::string text;
};

inline std::vector<Utterance> read_transcript(const std::string& path) {
  std::vector<Utterance> out;
  std::ifstream in(path);
  std::string line;
  while (std::getline(in, line)) {
    std::istringstream ss(line);
    Utterance u;
    ss >> u.t;
    std::getline(ss >> std::ws, u.text);
    out.push_back(u);
  }
  return out;
}

inline bool contains(const std::string& s, const std::string& what) {
  return s.find(what) != std::string::npos;
}

}  // namespace e2e
