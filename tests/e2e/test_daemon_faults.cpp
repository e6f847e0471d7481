// hidad under faults: a corrupt model, a missing microphone, a camera unplugged mid-scan,
// garbage on the control socket, and SIGTERM. Each must leave a running (or cleanly stopped)
// daemon that says what happened.
#include <chrono>
#include <csignal>
#include <thread>
#include <unistd.h>

#include "e2e.hpp"
#include "hida/core/error.hpp"
#include "hida/daemon/daemon.hpp"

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
      const std::string cmd = std::string("exec " HIDAD_EXE " --state-dir ") + dir + "/state --socket " + socket_ +
                              " " + args + " > " + dir + "/log.txt 2>&1";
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
    } catch (const hida::Error&) {
      return false;
    }
  }
  std::string ask(const std::string& line) const { return hida::daemon::control_request(socket_, line, 15.0); }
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
  std::vector<Utterance> transcript() const { return read_transcript(dir_ + "/out/transcript.txt"); }

 private:
  std::string dir_, socket_;
  pid_t pid_ = -1;
};

std::string config_file(const std::string& dir, const std::string& body) {
  fs::create_directories(dir);
  std::ofstream(dir + "/hida.yaml") << body;
  return dir + "/hida.yaml";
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
  Daemon d(dir, "--config " + config_file(dir, "voice:\n  capture_device: \"null\"\n") + " --audio-out " + dir + "/out");
  ASSERT_TRUE(d.answers()) << d.log();
  EXPECT_EQ(d.ask("frobnicate the widget").rfind("error:", 0), 0u);
  EXPECT_EQ(d.ask(std::string("\x01\x02\x03", 3)).rfind("error:", 0), 0u);
  EXPECT_EQ(d.ask("export 42").rfind("error:", 0), 0u);
  EXPECT_EQ(d.ask("export banana").rfind("error:", 0), 0u);
  EXPECT_TRUE(contains(d.ask("status"), "\"state\":\"idle\""));
  // Typed commands enter the dialogue like spoken ones.
  EXPECT_TRUE(contains(d.ask("say find a chair"), "No scan yet"));
  EXPECT_EQ(d.ask("scans"), "no saved scans\n");
  EXPECT_EQ(d.terminate(2s), 0) << d.log();
}

TEST(DaemonFaults, AMissingMicrophoneIsLoggedAndTheDaemonKeepsServing) {
  const std::string dir = tmp("nomic");
  fs::remove_all(dir);
  Daemon d(dir, "--config " + config_file(dir, "voice:\n  capture_device: hw:CARD=NoSuchHeadset\n") +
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
  Daemon d(dir, "--config " + config_file(dir, "perception:\n  model: " + dir + "/broken.safetensors\n") +
                    " --replay " + recording() + " --audio-in " + spoken_script() + " --audio-out " + dir +
                    "/out --exit-when-done");
  ASSERT_TRUE(eventually([&] { return transcript_has(d.transcript(), "cannot recognise objects"); }, 10s))
      << d.log();
  ASSERT_TRUE(eventually([&] { return transcript_has(d.transcript(), "Scan done"); }, 120s)) << d.log();
  // "find a chair" is answered honestly, "obstacles" from raw geometry.
  EXPECT_TRUE(eventually([&] { return transcript_has(d.transcript(), "cannot recognise objects now"); }, 60s))
      << d.log();
  EXPECT_TRUE(eventually(
      [&] {
        const auto t = d.transcript();
        return transcript_has(t, "ree") || transcript_has(t, "locked") || transcript_has(t, "bstacle") ||
               transcript_has(t, "nscanned");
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
  Daemon d(dir, "--config " + config_file(dir, "voice:\n  capture_device: \"null\"\nsensor:\n  reconnect_max_s: 0.5\n") +
                    " --replay " + rec + " --audio-out " + dir + "/out");
  ASSERT_TRUE(d.answers()) << d.log();
  d.ask("say start");
  std::this_thread::sleep_for(3s);
  fs::rename(rec + "/depth", rec + "/depth-unplugged");
  EXPECT_TRUE(eventually([&] { return transcript_has(d.transcript(), "Camera problem"); }, 10s)) << d.log();
  fs::rename(rec + "/depth-unplugged", rec + "/depth");
  EXPECT_TRUE(eventually([&] { return transcript_has(d.transcript(), "Camera is back"); }, 10s)) << d.log();
  EXPECT_TRUE(d.answers());
  EXPECT_EQ(d.terminate(2s), 0) << d.log();
}

TEST(DaemonFaults, SighupReloadsTheConfigAndABadOneIsRefused) {
  const std::string dir = tmp("sighup");
  fs::remove_all(dir);
  const std::string config = config_file(dir, "voice:\n  capture_device: \"null\"\ndaemon:\n  log_level: info\n");
  Daemon d(dir, "--config " + config + " --audio-out " + dir + "/out");
  ASSERT_TRUE(d.answers()) << d.log();
  std::ofstream(config) << "voice:\n  capture_device: \"null\"\ndaemon:\n  log_level: info\nguidance:\n  range_m: 3.5\n";
  d.signal(SIGHUP);
  EXPECT_TRUE(eventually([&] { return contains(d.log(), "configuration reloaded"); }, 5s)) << d.log();
  std::ofstream(config) << "guidance:\n  range_m: lots\n";
  d.signal(SIGHUP);
  EXPECT_TRUE(eventually([&] { return contains(d.log(), "reload failed, keeping the old configuration"); }, 5s))
      << d.log();
  EXPECT_TRUE(contains(d.log(), "guidance.range_m")) << d.log();
  // Typed settings enter like spoken ones.
  d.ask("set range 3 meters");
  EXPECT_TRUE(eventually([&] { return contains(d.log(), "guidance: range 3.0 m"); }, 5s)) << d.log();
  EXPECT_EQ(d.terminate(2s), 0) << d.log();
}

TEST(DaemonFaults, SigtermMidScanStopsWithinTwoSecondsAndKeepsWhatWasScanned) {
  const std::string dir = tmp("sigterm-scan");
  fs::remove_all(dir);
  Daemon d(dir, "--config " + config_file(dir, "voice:\n  capture_device: \"null\"\n") + " --replay " + recording() +
                    " --audio-out " + dir + "/out");
  ASSERT_TRUE(d.answers()) << d.log();
  d.ask("say start");
  ASSERT_TRUE(eventually([&] { return contains(d.ask("status"), "\"state\":\"scanning\""); }, 5s)) << d.log();
  std::this_thread::sleep_for(3s);  // a few seconds of the spin, far from its end
  EXPECT_EQ(d.terminate(2s), 0) << d.log();
  const std::string saved = dir + "/state/scans/1";
  ASSERT_TRUE(fs::exists(saved + "/summary.json")) << d.log();
  std::ifstream in(saved + "/summary.json");
  const std::string summary((std::istreambuf_iterator<char>(in)), {});
  EXPECT_TRUE(contains(summary, "\"segmented\": false")) << summary;
  EXPECT_GT(fs::file_size(saved + "/cloud.ply"), 100000u);  // thousands of fused points
  EXPECT_GT(fs::file_size(saved + "/trajectory.txt"), 0u);
}
