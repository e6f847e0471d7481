// The README's main job as a test: hidad replays the bundled simulated doorway spin with the
// bundled spoken script (wake, "scan", spin, "find a chair", "obstacles") and must scan, answer
// and save the scan, writing what it says as speech.wav and transcript.txt.
#include <cmath>
#include <cstring>
#include <fstream>
#include <iterator>
#include <nlohmann/json.hpp>

#include "e2e.hpp"
#include "hida/core/labels.hpp"
#include "hida/core/point_cloud.hpp"
#include "hida/core/pose.hpp"
#include "hida/guidance/guidance.hpp"
#include "hida/wording/wording.hpp"

using namespace e2e;

namespace {

struct Cycle {
  CommandResult result;
  std::string dir;
  std::vector<Utterance> transcript;
};

std::string write_config(const std::string& path, const std::string& model) {
  std::ofstream(path) << "perception:\n  model: " << model << "\ndaemon:\n  log_level: info\n";
  return path;
}

// The file's modification time, as a string: what the cached cycle was made from.
std::string stamp_of(const std::string& path) {
  return std::to_string(fs::last_write_time(path).time_since_epoch().count());
}

// The wear cycle both tests read. CTest runs each case as its own process, possibly at the same
// time, so the first one runs hidad under a lock and leaves its exit code and log beside the
// outputs; the others wait and read them. The stamp (hidad's and the model's modification times)
// keeps a later build from reading an older binary's cycle.
const Cycle& default_cycle() {
  static const Cycle c = [] {
    Cycle c;
    c.dir = tmp("cycle");
    const std::string model = HIDA_SOURCE_DIR "/models/hida-ddunet-s.safetensors";
    const std::string stamp = stamp_of(HIDAD_EXE) + " " + stamp_of(model);
    locked(c.dir, [&] {
      std::string made;
      std::getline(std::ifstream(c.dir + "/stamp"), made);
      if (made != stamp) {
        fs::remove_all(c.dir);
        fs::create_directories(c.dir);
        const std::string config = write_config(c.dir + "/hida.yaml", model);
        const CommandResult r = run_command(
            "timeout 300 " HIDAD_EXE " --config " + config + " --replay " + recording() +
            " --audio-in " + spoken_script() + " --audio-out " + c.dir + "/out --state-dir " +
            c.dir + "/state --socket " + c.dir + "/control.sock --exit-when-done");
        std::ofstream(c.dir + "/log.txt") << r.output;
        std::ofstream(c.dir + "/exit_code") << r.code;
        std::ofstream(c.dir + "/stamp") << stamp << "\n";
      }
      std::ifstream(c.dir + "/exit_code") >> c.result.code;
      std::ostringstream log;
      log << std::ifstream(c.dir + "/log.txt").rdbuf();
      c.result.output = log.str();
    });
    c.transcript = read_transcript(c.dir + "/out/transcript.txt");
    return c;
  }();
  return c;
}

// The first utterance after `after` that contains `what`, or null.
const Utterance* said(const std::vector<Utterance>& t, const std::string& what, double after = -1) {
  for (const Utterance& u : t)
    if (u.t > after && contains(u.text, what)) return &u;
  return nullptr;
}

std::string transcript_text(const std::vector<Utterance>& t) {
  std::string s;
  for (const Utterance& u : t) s += std::to_string(u.t) + " " + u.text + "\n";
  return s;
}

}  // namespace

TEST(DaemonReplay, RunsTheWholeWearCycle) {
  const Cycle& c = default_cycle();
  ASSERT_EQ(c.result.code, 0) << c.result.output;
  const std::string log = c.result.output;
  for (const char* line : {"dialogue: idle -> listening", "scan: started", "scan: done",
                           "perception: PRE", "scans: saved scan 1", "hidad: replay finished"})
    EXPECT_TRUE(contains(log, line)) << "log lacks '" << line << "'\n" << log;
  // The first pass's one-time costs are paid on a simulated room before the daemon is ready,
  // not by the wearer's first scan.
  ASSERT_TRUE(contains(log, "perception: warmed up")) << log;
  EXPECT_LT(log.find("perception: warmed up"), log.find("hidad: ready")) << log;

  const Utterance* done = said(c.transcript, "Ready.");
  ASSERT_TRUE(done) << transcript_text(c.transcript);
  // After the result: the answer to "find a chair" and to "obstacles", in that order.
  const Utterance* find = said(c.transcript, "hair", done->t);
  ASSERT_TRUE(find) << transcript_text(c.transcript);
  bool answered_obstacles = false;
  for (const Utterance& u : c.transcript)
    answered_obstacles |=
        u.t > find->t && (contains(u.text, "ree") || contains(u.text, "locked") ||
                          contains(u.text, "nscanned") || contains(u.text, "bstacle"));
  EXPECT_TRUE(answered_obstacles) << transcript_text(c.transcript);

  // What it said is audible, and the scan is saved whole.
  EXPECT_GT(fs::file_size(c.dir + "/out/speech.wav"), 16000u * 2 * 2);
  // With it, for the helper over ssh: the cloud in class colours, and a top view of each answer
  // with its route, numbered in the order asked.
  for (const char* f : {"cloud.ply", "classes.ply", "topview.png", "summary.json", "trajectory.txt",
                        "answer-1-find-chair.png", "answer-2-obstacles.png"})
    EXPECT_TRUE(fs::exists(c.dir + "/state/scans/1/" + f)) << f;
  const hida::PointCloud classes = hida::read_ply(c.dir + "/state/scans/1/classes.ply");
  const hida::PointCloud labelled = hida::read_ply(c.dir + "/state/scans/1/cloud.ply");
  ASSERT_EQ(classes.size(), labelled.size());
  ASSERT_TRUE(classes.has_rgb() && labelled.has_labels());
  for (size_t i = 0; i < labelled.size(); i += 97) {
    const int k = hida::class_from_nyu40(labelled.semantic[i]);
    EXPECT_EQ(classes.rgb[i], k >= 0 ? hida::kClassColours[size_t(k)] : hida::kUnlabelledColour);
  }
  const auto summary = nlohmann::json::parse(std::ifstream(c.dir + "/state/scans/1/summary.json"));
  EXPECT_GT(summary["points"].get<int>(), 10000);
  // What the wearer heard of the scan is the saved summary's, and it says how sure it is of each
  // object: only the certain ones are named.
  ASSERT_TRUE(summary.contains("summary")) << summary.dump(1);
  EXPECT_EQ(done->text, "Ready. " + summary["summary"]["said"].get<std::string>());
  // Every object it names as certain is of a class the simulator placed in the room (the shipped
  // thresholds may name none: then it says so, and what it is unsure of).
  std::set<std::string> placed;
  for (const auto& o :
       nlohmann::json::parse(std::ifstream(recording() + "/objects.json"))["objects"])
    placed.insert(o["class"].get<std::string>());
  for (const auto& o : summary["summary"]["objects"]) {
    ASSERT_TRUE(o["certain"].is_boolean()) << o.dump();
    if (o["certain"].get<bool>()) {
      EXPECT_TRUE(placed.count(o["class"].get<std::string>())) << o.dump();
    }
  }
  EXPECT_FALSE(summary["summary"]["said"].get<std::string>().empty());
  // The scan was not cut short: it covers most of the 20 s spin. (Not all of it, and not a
  // frame count: the replay runs in real time, so on a loaded machine the reader and the
  // tracker fall behind and the ring drops frames -- that is what a slow wearable would do.)
  const auto trajectory = hida::read_tum_trajectory(c.dir + "/state/scans/1/trajectory.txt");
  ASSERT_GT(trajectory.size(), 50u);
  EXPECT_GT(trajectory.back().timestamp - trajectory.front().timestamp, 10.0);

  // Its raw stream is kept beside it (daemon.keep_raw_scans), a recording `hida replay` reads:
  // every frame the tracker was given, less those counted as dropped. Its writer runs only when
  // the CPU is otherwise idle, so on a loaded machine it may keep few, or none: then there is no
  // raw/ and the journal says so (RawRecording's own tests replay one whatever the load).
  if (!summary.contains("raw")) {
    EXPECT_TRUE(contains(log, "raw recording not kept: none of its")) << log;
    EXPECT_FALSE(fs::exists(c.dir + "/state/scans/1/raw"));
    return;
  }
  const int raw_frames = summary["raw"]["frames"].get<int>();
  EXPECT_EQ(raw_frames + summary["raw"]["dropped"].get<int>(), int(trajectory.size()));
  EXPECT_GT(raw_frames, 0);
  const CommandResult replay =
      run_command(std::string(HIDA_EXE) + " replay " + c.dir + "/state/scans/1/raw");
  ASSERT_EQ(replay.code, 0) << replay.output;
  EXPECT_TRUE(contains(replay.output, "frames:      " + std::to_string(raw_frames) + "\n"))
      << replay.output;
}

// The energy of each channel of a stereo 16-bit WAV over the frames where the channels differ.
static bool stereo_difference_energy(const std::string& path, double& left, double& right) {
  std::ifstream f(path, std::ios::binary);
  const std::string bytes((std::istreambuf_iterator<char>(f)), std::istreambuf_iterator<char>());
  if (bytes.size() < 12 || bytes.compare(0, 4, "RIFF") != 0 || bytes.compare(8, 4, "WAVE") != 0)
    return false;
  auto u32 = [&](size_t at) {
    uint32_t v = 0;
    std::memcpy(&v, bytes.data() + at, 4);
    return v;
  };
  int channels = 0;
  left = right = 0;
  for (size_t at = 12; at + 8 <= bytes.size();) {
    const std::string id = bytes.substr(at, 4);
    const size_t size = std::min<size_t>(u32(at + 4), bytes.size() - at - 8);
    if (id == "fmt " && size >= 4) channels = static_cast<unsigned char>(bytes[at + 10]);
    if (id == "data") {
      if (channels != 2) return false;
      for (size_t i = at + 8; i + 4 <= at + 8 + size; i += 4) {
        int16_t l = 0, r = 0;
        std::memcpy(&l, bytes.data() + i, 2);
        std::memcpy(&r, bytes.data() + i + 2, 2);
        if (l != r) left += double(l) * l, right += double(r) * r;
      }
      return true;
    }
    at += 8 + size + (size & 1);
  }
  return false;
}

// "Find a chair" names a chair the simulator placed, within a clock sector and half a metre of
// where it says, and not much farther than the nearest one (guidance ranks a certain chair before
// a nearer one it is unsure of, so the nearest is not always the one named). The shipped model is
// weak (models/MODEL_CARD.md), so this also guards the map it is given: while the map dropped the
// points that had no normal (chair legs and edges), the model called the demo's chairs doors and
// this answer named a chair three metres away.
TEST(DaemonReplay, FindsTheChairTheSimulatorPlacedInTheRightDirection) {
  const Cycle& c = default_cycle();
  ASSERT_EQ(c.result.code, 0);
  const Utterance* done = said(c.transcript, "Ready.");
  ASSERT_TRUE(done);
  const Utterance* find = said(c.transcript, "hair", done->t);
  ASSERT_TRUE(find);
  ASSERT_FALSE(contains(find->text, "No chair")) << find->text;

  // What was said of the chair: its first figure ("2.3 metres", "2 metres", "40 centimetres")
  // and the clock hour after it.
  double metres = -1;
  size_t after = std::string::npos;
  for (size_t i = 0; i < find->text.size() && after == std::string::npos; ++i)
    if (std::isdigit(static_cast<unsigned char>(find->text[i]))) {
      char* end = nullptr;
      metres = std::strtod(find->text.c_str() + i, &end);
      if (std::string_view(end).starts_with(" centimetre")) metres /= 100;
      after = static_cast<size_t>(end - find->text.c_str());
    }
  int said_sector = -1;
  size_t said_at = std::string::npos;
  for (int s = 0; s < 12; ++s) {
    const size_t at = find->text.find(
        ", " + hida::wording::direction_words(s, hida::wording::Directions::clock), after);
    if (at < said_at) said_at = at, said_sector = s;
  }
  ASSERT_GE(said_sector, 0) << find->text;

  // Ground truth: the wearer at the end of the spin, and the nearest point of each chair the
  // simulator placed (its oriented box's footprint).
  const auto gt = hida::read_tum_trajectory(recording() + "/groundtruth.txt");
  const hida::guidance::WearerPose wearer =
      hida::guidance::wearer_pose_from_camera(gt.back().world_from_sensor);
  const auto objects = nlohmann::json::parse(std::ifstream(recording() + "/objects.json"));
  double nearest = 1e9;
  bool matched = false;
  std::string chairs;
  for (const auto& o : objects["objects"]) {
    if (o["class"] != "chair") continue;
    const double cx = o["center"][0], cy = o["center"][1], hx = o["half_extents"][0],
                 hy = o["half_extents"][1];
    const double yaw = o["yaw"];
    const double dx = wearer.x - cx, dy = wearer.y - cy;
    const double lx = std::cos(yaw) * dx + std::sin(yaw) * dy,
                 ly = -std::sin(yaw) * dx + std::cos(yaw) * dy;
    const double nx = std::clamp(lx, -hx, hx), ny = std::clamp(ly, -hy, hy);
    const double px = cx + std::cos(yaw) * nx - std::sin(yaw) * ny,
                 py = cy + std::sin(yaw) * nx + std::cos(yaw) * ny;
    const double d = std::hypot(px - wearer.x, py - wearer.y);
    const double bearing = std::atan2(py - wearer.y, px - wearer.x) - wearer.yaw;
    const int sector =
        hida::guidance::sector_of_bearing(std::atan2(std::sin(bearing), std::cos(bearing)));
    const int off = std::abs(sector - said_sector) % 12;
    matched |= std::min(off, 12 - off) <= 1 && std::abs(d - metres) <= 0.5;
    nearest = std::min(nearest, d);
    chairs += " " + std::to_string(sector) + "@" + std::to_string(d).substr(0, 4);
  }
  ASSERT_LT(nearest, 1e9) << "the simulator placed no chair in room 1";
  EXPECT_TRUE(matched) << "said '" << find->text << "'; chairs (sector@metres):" << chairs;
  // Not across the room when a chair is at hand: guidance may pass over a nearer chair it is
  // unsure of for a certain one (on the demo's replay the nearest, 1.1 m away, is unsure and a
  // certain one at 2.2 m is named), but never for one beyond the next group of furniture.
  EXPECT_LE(metres, nearest + 1.5)
      << find->text << "; the nearest chair is " << nearest << " m away";

  // Then the beacon points at the chair named: its ticks, the only sound in speech.wav that
  // differs between the ears (speech is in both), are on the side of the hour said.
  EXPECT_TRUE(contains(c.result.output, "beacon: toward the chair")) << c.result.output;
  double left = 0, right = 0;
  ASSERT_TRUE(stereo_difference_energy(c.dir + "/out/speech.wav", left, right));
  ASSERT_GT(left + right, 0) << "no beacon tick in speech.wav";
  if (said_sector >= 1 && said_sector <= 5) { EXPECT_GT(right, left) << find->text; }
  if (said_sector >= 7 && said_sector <= 11) { EXPECT_GT(left, right) << find->text; }
}
