// Every sentence the wearer hears, in one place, so that one person can review all of them: the
// answers to "obstacles" and "find" (the actionable part first, within a word budget), the scan
// summary, the dialogue's prompts and confirmations, and the daemon's notices. The modules that
// decide *what* to say (guidance's reports, voice's dialogue, the daemon's threads) call in
// here for the words. Wording reads guidance's scene and reports; it owns no state but Speech's
// place in the answer being spoken.
#pragma once

#include <string>
#include <string_view>
#include <vector>

#include "hida/guidance/guidance.hpp"

namespace hida::wording {

// ---- Directions, distances and answers ----

enum class Verbosity { brief, normal, detailed };
enum class Directions { clock, relative };  // "two o'clock" or "half right" (guidance.wording)
enum class Units { metres, feet, steps };
Verbosity parse_verbosity(std::string_view);  // throws hida::Error naming the value
Directions parse_directions(std::string_view);
Units parse_units(std::string_view);  // "metres" | "feet" | "steps"
const char* to_string(Units);

// How directions and distances are said.
struct Phrasing {
  Directions directions = Directions::clock;
  Units units = Units::metres;
  double step_m = guidance::Settings{}.step_length_m;
};
Phrasing phrasing_of(
    const guidance::Settings&);  // throws hida::Error on a wording or units it does not know
int word_budget(Verbosity);      // brief 8, normal 20, detailed 40
int count_words(std::string_view text);

std::string direction_words(int sector, Directions);  // "two o'clock" | "half right"
// Metres: "2.3 metres", "1 metre", "2 metres"; under a metre "40 centimetres" (to 10 cm).
// Feet: whole feet, "1 foot", "7 feet". Steps: "half a step", "1.5 steps" (half steps up to 3),
// "4 steps"; under half a step "within a step".
std::string distance_words(double metres, const Phrasing&);

// One thing worth saying, in a short form (at most the brief budget of 8 words) and a long one.
// Brief and normal answers speak the short forms (normal fits more of them into its budget);
// detailed answers the long ones. An empty form is skipped (said within another sentence).
// An essential sentence (the way to go) is said in the same chunk as the one before it, even
// past the budget.
struct Sentence {
  std::string brief;
  std::string full;
  bool essential = false;
};
std::vector<Sentence> describe(const guidance::SceneModel&, const guidance::ObstacleReport&,
                               const Phrasing&);
std::vector<Sentence> describe(const guidance::SceneModel&, const guidance::FindReport&,
                               const Phrasing&);

// What the wearer hears when a scan is done (pose: where the wearer stands then): the certain
// objects only, doors first, each class counted by where it is -- "A door behind you. Two
// chairs on your left, a desk ahead." -- and how many more it is unsure of.
std::string summary_words(const guidance::SceneModel&, const guidance::WearerPose&);

// The answer being spoken: its sentences, most urgent first, handed out a word budget at a
// time ("more" continues where the last chunk stopped, "repeat" says the last chunk again).
class Speech {
 public:
  explicit Speech(Verbosity verbosity = Verbosity::normal) : verbosity_(verbosity) {}
  std::string say(std::vector<Sentence> sentences);  // first chunk of a new answer
  std::string more();                                // next chunk; "Nothing more." at the end
  const std::string& repeat() const { return last_; }
  bool has_more() const { return next_ < sentences_.size(); }
  void set_verbosity(Verbosity v) { verbosity_ = v; }

 private:
  std::string next_chunk();
  Verbosity verbosity_;
  std::vector<Sentence> sentences_;
  size_t next_ = 0;
  std::string last_;
};

// ---- The dialogue (voice::Dialogue) ----

inline constexpr const char* kSomethingWentWrong = "Something went wrong.";
inline constexpr const char* kCancelled = "Cancelled.";
inline constexpr const char* kSayYesOrNo = "Say yes or no.";
inline constexpr const char* kScanning = "Scanning. Turn slowly all the way round.";
inline constexpr const char* kAlreadyScanning = "Already scanning.";
inline constexpr const char* kHalfWay = "Half way.";
inline constexpr const char* kKeepTurning = "Keep turning.";
inline constexpr const char* kScanCovered = "Done. Thinking.";  // all 12 sectors seen
inline constexpr const char* kTimeIsUp = "Time is up. Thinking.";
inline constexpr const char* kScanCancelled = "Scan cancelled.";
inline constexpr const char* kStillScanning = "Still scanning. Ask again when I say ready.";
inline constexpr const char* kReady = "Ready.";
inline constexpr const char* kScanFailed = "The scan failed. Say scan to try again.";
inline constexpr const char* kProcessingTooLong =
    "Processing took too long. Say scan to try again.";
// Said when a query comes before any scan, by the dialogue and by the daemon when its scene is
// gone. It teaches "scan", the start word heard best in noise.
inline constexpr const char* kNoSceneYet = "No scan yet. Say scan.";
inline constexpr const char* kNothingToRepeat = "Nothing to repeat.";
inline constexpr const char* kNothingToAnswer = "Nothing to answer.";  // yes / no, unasked
inline constexpr const char* kSayHelp = "Say help.";                   // an unknown command
inline constexpr const char* kFaster = "Faster.";
inline constexpr const char* kSlower = "Slower.";
inline constexpr const char* kLouder = "Louder.";
inline constexpr const char* kQuieter = "Quieter.";

// A command asked back when the recogniser is unsure: "find the desk" -> "Find the desk?".
std::string question(std::string_view command_words);
// What is spoken is what is applied: a range or rate outside the bounds is clamped, and the
// wearer hears the value used ("Range 3 metres." / "Range 5 metres, the nearest range I use.").
std::string range_set(double applied_m, double asked_m);
std::string rate_set(int applied_wpm, int asked_wpm);
std::string verbosity_set(std::string_view verbosity);  // "brief" -> "Brief."
std::string units_set(std::string_view units);          // "feet" -> "Distances in feet."
// The spoken help. It teaches the words the recogniser hears best: "scan" and "cancel" are heard
// in noise where "start" and "stop" often are not (`hida bench voice` per phrase).
std::string help(std::string_view wake_phrase);

// ---- The daemon ----

// When a scan's result is ready: "Ready. " and the summary of what is certain (summary_words);
// an empty summary (no model to recognise objects) says how to ask for obstacles instead.
std::string scan_ready(std::string_view summary);
// A find with no model to recognise objects (the summary said so once already).
inline constexpr const char* kCannotRecognise =
    "I cannot recognise objects now. Say obstacles for what is around you.";
inline constexpr const char* kScanNotProcessed = "Sorry, I could not process the scan.";
inline constexpr const char* kNoModel =
    "I cannot recognise objects: the model file is missing or damaged. Obstacle warnings still "
    "work.";
inline constexpr const char* kOldestScansRemoved = "Storage full, oldest scans removed.";
inline constexpr const char* kScanNotSaved = "Scan not saved: storage full.";
inline constexpr const char* kCameraBack = "Camera is back.";
// The beacon after a find ends: the wearer is there ("Here is the chair."), or tracking was lost.
std::string beacon_reached(std::string_view class_name);
inline constexpr const char* kBeaconLost = "Beacon stopped: I lost track of where you are.";
std::string camera_problem(std::string_view what);  // "Camera problem: WHAT. Reconnecting."

}  // namespace hida::wording
