#pragma once

#include <string>
#include <nlohmann/json.hpp>

namespace hida::daemon {

// JSON text for hidactl and saved summaries. Strings come from files and paths (a model header,
// a folder name) and may hold bytes that are not UTF-8: they are replaced by U+FFFD, so that
// status keeps answering exactly when something is wrong with a file.
inline std::string json_text(const nlohmann::json& j, int indent = -1) {
  return j.dump(indent, ' ', false, nlohmann::json::error_handler_t::replace);
}

}  // namespace hida::daemon
