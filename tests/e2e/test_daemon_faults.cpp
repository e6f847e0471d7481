// hidad under faults: a corrupt model, a missing microphone, a camera unplugged mid-scan,
// garbage on the control socket, and SIGTERM. Each must leave a running (or cleanly stopped)
// daemon that says what happened.
#include <algorithm>
#include <chrono>
#include <csignal>
#include <cstring>
#include <thread>
#include <unistd.h>

#include "e2e.hpp"
#include "hida/core/error.hpp"
#include "hida/daemon/daemon.hpp"
#include <nlohmann/json.hpp>

using namespace e2e;
using namespace std::chrono_literals;

namespace {

// hidad in the background, its output in DIR/log.txt.
class Daemon {
 public:
  Daemon(const std::string& dir, const std::string& args) : dir_(dir) {
    fs::create_directories(dir);
    socket_ = dir + "/control.sock";
    pid_ = ::fork();
    if (pid_ == 0) {
      const std::string cmd = std::string("exec " HIDAD_EXE " --state-dir ") + dir +
                              "/state --socket " + socket_ + " " + args + " > " + dir +
                              "/log.txt 2>&1";
      ::execl("/bin/sh", "sh", "-c", cmd.c_str(), nullptr);
      ::_exit(127);
    }
    // Ready when the control socket answers.
    for (int i = 0; i < 200 && !answers(); ++i) std::this_thread::sleep_for(50ms);
  }
  ~Daemon() {
    if (pid_ > 0) {
      ::kill(pid_, SIGKILL);
      ::waitpid(pid_, nullptr, 0);
    }
  }
  bool answers() const {
    try {
      hida::daemon::control_request(socket_, "status", 1.0);
      return true;
    } catch (const hida::Error&) { return false; }
  }
  std::string ask(const std::string& line) const {
    return hida::daemon::control_request(socket_, line, 15.0);
  }
  // SIGTERM; returns the exit code, or -1 if it did not exit within `limit`.
  int terminate(std::chrono::milliseconds limit) {
    ::kill(pid_, SIGTERM);
    const auto deadline = std::chrono::steady_clock::now() + limit;
    int status = 0;
    while (std::chrono::steady_clock::now() < deadline) {
      if (::waitpid(pid_, &status, WNOHANG) == pid_) {
        pid_ = -1;
        return WIFEXITED(status) ? WEXITSTATUS(status) : -1;
      }
      std::this_thread::sleep_for(20ms);
    }
    return -1;
  }
  void signal(int sig) const { ::kill(pid_, sig); }
  std::string log() const {
    std::ifstream in(dir_ + "/log.txt");
    return std::string(std::istreambuf_iterator<char>(in), {});
  }
  std::vector<Utterance> transcript() const {
    return read_transcript(dir_ + "/out/transcript.txt");
  }

 private:
  std::string dir_, socket_;
  pid_t pid_ = -1;
};

std::string config_file(const std::string& dir, const std::string& body) {
  fs::create_directories(dir);
  std::ofstream(dir + "/hida.yaml") << body;
  return dir + "/hida.yaml";
}

// One test's fresh folder, its config (no microphone, plus `yaml`) and the arguments that run
// hidad on them without a replay.
struct DaemonSetup {
  std::string dir, config, args;
};
DaemonSetup quiet_setup(const std::string& name, const std::string& yaml = "") {
  DaemonSetup s;
  s.dir = tmp(name);
  fs::remove_all(s.dir);
  s.config = config_file(s.dir, "voice:\n  capture_device: \"null\"\n" + yaml);
  s.args = "--config " + s.config + " --audio-out " + s.dir + "/out";
  return s;
}

bool transcript_has(const std::vector<Utterance>& t, const std::string& what) {
  for (const Utterance& u : t)
    if (contains(u.text, what)) return true;
  return false;
}

// Polls `pred` for up to `limit`.
template <typename P>
bool eventually(P pred, std::chrono::seconds limit) {
  const auto end = std::chrono::steady_clock::now() + limit;
  while (std::chrono::steady_clock::now() < end) {
    if (pred()) return true;
    std::this_thread::sleep_for(100ms);
  }
  return pred();
}

}  // namespace

TEST(DaemonFaults, GarbageOnTheControlSocketGetsAnErrorAndSigtermStopsWithinTwoSeconds) {
  const std::string dir = tmp("garbage");
  fs::remove_all(dir);
  Daemon d(dir, "--config " + config_file(dir, "voice:\n  capture_device: \"null\"\n") +
                    " --audio-out " + dir + "/out");
  ASSERT_TRUE(d.answers()) << d.log();
  EXPECT_EQ(d.ask("frobnicate the widget").rfind("error:", 0), 0u);
  EXPECT_EQ(d.ask(std::string("\x01\x02\x03", 3)).rfind("error:", 0), 0u);
  EXPECT_EQ(d.ask("export 42").rfind("error:", 0), 0u);
  EXPECT_EQ(d.ask("export banana").rfind("error:", 0), 0u);
  EXPECT_TRUE(contains(d.ask("status"), "\"state\":\"idle\""));
  // Typed commands enter the dialogue like spoken ones.
  EXPECT_TRUE(contains(d.ask("say find a chair"), "No scan yet"));
  EXPECT_EQ(d.ask("scans"), "no saved scans\n");
  EXPECT_EQ(d.ask("scans json"), "[]\n");
  EXPECT_EQ(d.terminate(2s), 0) << d.log();
}

TEST(DaemonFaults, AMissingMicrophoneIsLoggedAndTheDaemonKeepsServing) {
  const std::string dir = tmp("nomic");
  fs::remove_all(dir);
  Daemon d(dir, "--config " +
                    config_file(dir, "voice:\n  capture_device: hw:CARD=NoSuchHeadset\n") +
                    " --audio-out " + dir + "/out");
  ASSERT_TRUE(d.answers()) << d.log();
  EXPECT_TRUE(eventually([&] { return contains(d.log(), "audio in:"); }, 5s)) << d.log();
  EXPECT_TRUE(contains(d.ask("status"), "\"state\""));
  EXPECT_EQ(d.terminate(2s), 0) << d.log();
}

TEST(DaemonFaults, ACorruptModelStillGivesObstacleWarnings) {
  const std::string dir = tmp("corrupt-model");
  fs::remove_all(dir);
  fs::create_directories(dir);
  std::ofstream(dir + "/broken.safetensors") << "\x10\x00\x00\x00\x00\x00\x00\x00{\"not\": json";
  Daemon d(dir, "--config " +
                    config_file(dir, "perception:\n  model: " + dir + "/broken.safetensors\n") +
                    " --replay " + recording() + " --audio-in " + spoken_script() +
                    " --audio-out " + dir + "/out --exit-when-done");
  ASSERT_TRUE(
      eventually([&] { return transcript_has(d.transcript(), "cannot recognise objects"); }, 10s))
      << d.log();
  ASSERT_TRUE(eventually([&] { return transcript_has(d.transcript(), "Ready."); }, 120s))
      << d.log();
  // "find a chair" is answered honestly, "obstacles" from raw geometry.
  EXPECT_TRUE(eventually(
      [&] { return transcript_has(d.transcript(), "cannot recognise objects now"); }, 60s))
      << d.log();
  EXPECT_TRUE(eventually(
      [&] {
        const auto t = d.transcript();
        return transcript_has(t, "ree") || transcript_has(t, "locked") ||
               transcript_has(t, "bstacle") || transcript_has(t, "nscanned");
      },
      60s))
      << d.log();
  EXPECT_TRUE(fs::exists(dir + "/state/scans/1/cloud.ply"));
}

TEST(DaemonFaults, ACameraUnpluggedMidScanIsSpokenAndRecovered) {
  const std::string dir = tmp("unplug");
  fs::remove_all(dir);
  fs::create_directories(dir);
  // A private copy of the recording whose depth folder disappears mid-scan and comes back.
  const std::string rec = dir + "/recording";
  fs::copy(recording(), rec, fs::copy_options::recursive);
  Daemon d(dir,
           "--config " +
               config_file(
                   dir, "voice:\n  capture_device: \"null\"\nsensor:\n  reconnect_max_s: 0.5\n") +
               " --replay " + rec + " --audio-out " + dir + "/out");
  ASSERT_TRUE(d.answers()) << d.log();
  d.ask("say start");
  std::this_thread::sleep_for(3s);
  fs::rename(rec + "/depth", rec + "/depth-unplugged");
  EXPECT_TRUE(eventually([&] { return transcript_has(d.transcript(), "Camera problem"); }, 10s))
      << d.log();
  fs::rename(rec + "/depth-unplugged", rec + "/depth");
  EXPECT_TRUE(eventually([&] { return transcript_has(d.transcript(), "Camera is back"); }, 10s))
      << d.log();
  EXPECT_TRUE(d.answers());
  EXPECT_EQ(d.terminate(2s), 0) << d.log();
}

TEST(DaemonFaults, SighupReloadsTheConfigAndABadOneIsRefused) {
  const std::string dir = tmp("sighup");
  fs::remove_all(dir);
  const std::string config =
      config_file(dir, "voice:\n  capture_device: \"null\"\ndaemon:\n  log_level: info\n");
  Daemon d(dir, "--config " + config + " --audio-out " + dir + "/out");
  ASSERT_TRUE(d.answers()) << d.log();
  std::ofstream(config)
      << "voice:\n  capture_device: \"null\"\ndaemon:\n  log_level: info\nguidance:\n  range_m: 3.5\n";
  d.signal(SIGHUP);
  EXPECT_TRUE(eventually([&] { return contains(d.log(), "configuration reloaded"); }, 5s))
      << d.log();
  std::ofstream(config) << "guidance:\n  range_m: lots\n";
  d.signal(SIGHUP);
  EXPECT_TRUE(eventually(
      [&] { return contains(d.log(), "reload failed, keeping the old configuration"); }, 5s))
      << d.log();
  EXPECT_TRUE(contains(d.log(), "guidance.range_m")) << d.log();
  // Typed settings enter like spoken ones.
  d.ask("set range 3 meters");
  EXPECT_TRUE(eventually([&] { return contains(d.log(), "guidance: range 3.0 m"); }, 5s))
      << d.log();
  EXPECT_EQ(d.terminate(2s), 0) << d.log();
}

TEST(DaemonFaults, SigtermMidScanStopsWithinTwoSecondsAndKeepsWhatWasScanned) {
  const std::string dir = tmp("sigterm-scan");
  fs::remove_all(dir);
  Daemon d(dir, "--config " + config_file(dir, "voice:\n  capture_device: \"null\"\n") +
                    " --replay " + recording() + " --audio-out " + dir + "/out");
  ASSERT_TRUE(d.answers()) << d.log();
  d.ask("say start");
  ASSERT_TRUE(eventually([&] { return contains(d.ask("status"), "\"state\":\"scanning\""); }, 5s))
      << d.log();
  std::this_thread::sleep_for(3s);  // a few seconds of the spin, far from its end
  EXPECT_EQ(d.terminate(2s), 0) << d.log();
  const std::string saved = dir + "/state/scans/1";
  ASSERT_TRUE(fs::exists(saved + "/summary.json")) << d.log();
  std::ifstream in(saved + "/summary.json");
  const std::string summary((std::istreambuf_iterator<char>(in)), {});
  EXPECT_TRUE(contains(summary, "\"segmented\": false")) << summary;
  EXPECT_GT(fs::file_size(saved + "/cloud.ply"), 100000u);  // thousands of fused points
  EXPECT_GT(fs::file_size(saved + "/trajectory.txt"), 0u);
  // And the raw stream, to replay it, unless the CPU was never idle enough to write a frame.
  if (contains(summary, "\"raw\"")) EXPECT_TRUE(fs::exists(saved + "/raw/depth.txt"));
  else EXPECT_TRUE(contains(d.log(), "raw recording not kept: none of its")) << d.log();
}

TEST(DaemonFaults, SighupWithAMissingModelKeepsTheWorkingModelAndConfiguration) {
  const std::string model = tmp("sighup-model") + "/model.safetensors";
  const DaemonSetup s = quiet_setup("sighup-model", "perception:\n  model: " + model + "\n");
  fs::copy_file(HIDA_SOURCE_DIR "/models/hida-ddunet-s.safetensors", model);
  Daemon d(s.dir, s.args);
  ASSERT_TRUE(eventually([&] { return d.answers(); }, 60s)) << d.log();
  const std::string before = nlohmann::json::parse(d.ask("status"))["model"];
  ASSERT_EQ(before.rfind("none", 0), std::string::npos) << before;
  // The model goes, and the config changes too: neither may be taken.
  fs::remove(model);
  std::ofstream(s.config) << "voice:\n  capture_device: \"null\"\nperception:\n  model: " << model
                          << "\ndaemon:\n  log_level: info\n";
  d.signal(SIGHUP);
  EXPECT_TRUE(eventually(
      [&] { return contains(d.log(), "reload failed, keeping the old configuration and model"); },
      10s))
      << d.log();
  EXPECT_TRUE(contains(d.log(), "model.safetensors: cannot open")) << d.log();
  EXPECT_FALSE(contains(d.log(), "configuration reloaded")) << d.log();
  EXPECT_EQ(nlohmann::json::parse(d.ask("status"))["model"], before);
  EXPECT_EQ(d.terminate(2s), 0) << d.log();
}

TEST(DaemonFaults, StatusStaysValidJsonWhenAModelPathIsNotUtf8) {
  // A missing model whose path holds bytes that are not UTF-8: its error message goes into status.
  const DaemonSetup s = quiet_setup(
      "not-utf8", "perception:\n  model: " + tmp("not-utf8") + "/caf\xe9\xff.safetensors\n");
  Daemon d(s.dir, s.args);
  ASSERT_TRUE(d.answers()) << d.log();
  for (int i = 0; i < 3; ++i) {
    const std::string reply = d.ask("status");
    ASSERT_EQ(reply.rfind("{", 0), 0u) << reply;
    const nlohmann::json j = nlohmann::json::parse(reply);
    const std::string model = j["model"];
    EXPECT_EQ(model.rfind("none: ", 0), 0u) << model;
    EXPECT_NE(model.find("caf\xef\xbf\xbd"), std::string::npos)
        << model;  // U+FFFD for the bad byte
  }
  EXPECT_EQ(d.terminate(2s), 0) << d.log();
}

TEST(DaemonFaults, ASecondDaemonOnTheSameSocketIsRefusedAndTheFirstStaysReachable) {
  const DaemonSetup s = quiet_setup("two-daemons");
  const std::string& dir = s.dir;
  const std::string& config = s.config;
  Daemon first(dir, s.args);
  ASSERT_TRUE(first.answers()) << first.log();
  const CommandResult second =
      run_command(std::string(HIDAD_EXE) + " --state-dir " + dir + "/state2 --socket " + dir +
                  "/control.sock --config " + config + " --audio-out " + dir + "/out2");
  EXPECT_NE(second.code, 0) << second.output;
  EXPECT_TRUE(contains(second.output, "another hidad is listening")) << second.output;
  EXPECT_TRUE(first.answers()) << first.log();
  // A regular file given as the socket is refused and left as it was.
  std::ofstream(dir + "/notes.txt") << "keep me";
  const CommandResult file =
      run_command(std::string(HIDAD_EXE) + " --state-dir " + dir + "/state3 --socket " + dir +
                  "/notes.txt --config " + config + " --audio-out " + dir + "/out3");
  EXPECT_NE(file.code, 0) << file.output;
  EXPECT_TRUE(contains(file.output, "exists and is not a socket")) << file.output;
  std::ifstream in(dir + "/notes.txt");
  EXPECT_EQ(std::string(std::istreambuf_iterator<char>(in), {}), "keep me");
  EXPECT_EQ(first.terminate(2s), 0) << first.log();
}

TEST(DaemonFaults, ExportCopiesTheScanIntoTheFolderHidactlIsGiven) {
  const DaemonSetup s = quiet_setup("export");
  const std::string& dir = s.dir;
  fs::create_directories(dir + "/state/scans/1");
  std::ofstream(dir + "/state/scans/1/summary.json") << "{}\n";
  std::ofstream(dir + "/state/scans/1/cloud.ply") << "ply\n";
  Daemon d(dir, s.args);
  ASSERT_TRUE(d.answers()) << d.log();
  const CommandResult r = run_command(std::string(HIDACTL_EXE) + " --socket " + dir +
                                      "/control.sock export 1 " + dir + "/copy");
  EXPECT_EQ(r.code, 0) << r.output;
  EXPECT_TRUE(fs::exists(dir + "/copy/summary.json")) << r.output;
  EXPECT_TRUE(fs::exists(dir + "/copy/cloud.ply")) << r.output;
  const CommandResult missing = run_command(std::string(HIDACTL_EXE) + " --socket " + dir +
                                            "/control.sock export 7 " + dir + "/copy7");
  EXPECT_NE(missing.code, 0);
  EXPECT_TRUE(contains(missing.output, "no saved scan 7")) << missing.output;
  // The same scan as `hidactl scans --json` lists it: a hand-made folder, so "segmented" is
  // unknown, and only stdout (a JSON array) is parsed.
  const CommandResult listed = run_command("{ " + std::string(HIDACTL_EXE) + " --socket " + dir +
                                           "/control.sock scans --json 2>/dev/null; }");
  ASSERT_EQ(listed.code, 0) << listed.output;
  const auto scans = nlohmann::json::parse(listed.output);
  ASSERT_EQ(scans.size(), 1u) << listed.output;
  EXPECT_EQ(scans[0]["id"], 1);
  EXPECT_EQ(scans[0]["path"], dir + "/state/scans/1");
  EXPECT_EQ(scans[0]["bytes"], 7);  // "{}\n" and "ply\n"
  EXPECT_EQ(scans[0]["files"], nlohmann::json({"cloud.ply", "summary.json"}));
  EXPECT_TRUE(scans[0]["segmented"].is_null()) << listed.output;
  EXPECT_EQ(d.terminate(2s), 0) << d.log();
}

TEST(DaemonFaults, AModelOfNaNWeightsIsRefusedAndSaidLikeAMissingOne) {
  const DaemonSetup s =
      quiet_setup("nan-model", "perception:\n  model: " + tmp("nan-model") + "/nan.safetensors\n");
  const std::string& dir = s.dir;
  // The shipped model with every weight NaN: the header stays valid, the file loads.
  std::ifstream in(HIDA_SOURCE_DIR "/models/hida-ddunet-s.safetensors", std::ios::binary);
  std::string bytes((std::istreambuf_iterator<char>(in)), {});
  uint64_t header = 0;
  std::memcpy(&header, bytes.data(), 8);
  std::fill(bytes.begin() + 8 + std::ptrdiff_t(header), bytes.end(), '\xff');
  std::ofstream(dir + "/nan.safetensors", std::ios::binary) << bytes;
  Daemon d(dir, s.args);
  ASSERT_TRUE(eventually([&] { return d.answers(); }, 60s)) << d.log();
  const std::string model = nlohmann::json::parse(d.ask("status"))["model"];
  EXPECT_EQ(model.rfind("none: ", 0), 0u) << model;
  EXPECT_NE(model.find("non-finite outputs"), std::string::npos) << model;
  EXPECT_TRUE(
      eventually([&] { return transcript_has(d.transcript(), "cannot recognise objects"); }, 10s))
      << d.log();
  EXPECT_EQ(d.terminate(2s), 0) << d.log();
}
