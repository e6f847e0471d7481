// JSON text for hidactl, saved summaries and the tools' --json output. Strings come from files,
// paths and command lines (a model header, a folder name, a recording's path) and may hold bytes
// that are not UTF-8: they are replaced by U+FFFD, so that status keeps answering, and a tool
// keeps printing, exactly when something is wrong with a file.
#pragma once

#include <string>
#include <nlohmann/json.hpp>

namespace hida {

inline std::string json_text(const nlohmann::json& j, int indent = -1) {
  return j.dump(indent, ' ', false, nlohmann::json::error_handler_t::replace);
}

}  // namespace hida
