// The dialogue's and the daemon's sentences that take a value; the fixed ones are in the header.
#include <string>

#include "hida/wording/wording.hpp"
#include "wording/words.hpp"

namespace hida::wording {

std::string question(std::string_view command_words) {
  return capitalised(std::string(command_words)) + "?";
}

std::string range_set(double applied_m, double asked_m) {
  return "Range " + tenths(applied_m) + (applied_m == 1 ? " metre" : " metres") +
         (applied_m != asked_m ? ", the nearest range I use." : ".");
}

std::string rate_set(int applied_wpm, int asked_wpm) {
  return "Rate " + std::to_string(applied_wpm) + " words a minute" +
         (applied_wpm != asked_wpm ? ", the nearest rate I use." : ".");
}

std::string verbosity_set(std::string_view verbosity) {
  return capitalised(std::string(verbosity)) + ".";
}

std::string units_set(std::string_view units) { return "Distances in " + std::string(units) + "."; }

std::string help(std::string_view wake_phrase) {
  return "Say " + std::string(wake_phrase) +
         ", then: scan, cancel, find and an object, obstacles, where can I go, "
         "set range and a number, repeat, more, brief, normal, detailed, in feet, in meters, "
         "in steps, louder, quieter, faster or slower.";
}

std::string scan_ready(std::string_view summary) {
  return summary.empty() ? "Ready. Say obstacles for what is around you."
                         : "Ready. " + std::string(summary);
}

std::string beacon_reached(std::string_view class_name) {
  return "Here is the " + spoken_class(class_name) + ".";
}

std::string camera_problem(std::string_view what) {
  return "Camera problem: " + std::string(what) + ". Reconnecting.";
}

}  // namespace hida::wording
