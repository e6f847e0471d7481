// How sure guidance is of an object: per-class score thresholds from the config, the model's
// weights file or the default, and the certainty of one scored object.
#include <algorithm>
#include <atomic>

#include "hida/core/log.hpp"
#include "hida/guidance/guidance.hpp"

namespace hida::guidance {

namespace {

// One list of per-class thresholds: the config's where it has one, else the model's, else
// `fallback` for every class. Returns where it came from.
template <typename ConfigList, typename ModelList>
const char* pick(std::array<float, kNumClasses>& out, const ConfigList& config,
                 const ModelList& model, float fallback) {
  if (config.size() == static_cast<size_t>(kNumClasses)) {
    std::copy(config.begin(), config.end(), out.begin());
    return "config";
  }
  if (model.size() == static_cast<size_t>(kNumClasses)) {
    std::copy(model.begin(), model.end(), out.begin());
    return "model";
  }
  out.fill(fallback);
  return "default";
}

// The maybe band lies below the certain threshold; one above it would make a score both.
void clamp_maybe(Confidence& c) {
  for (int k = 0; k < kNumClasses; ++k) c.maybe[k] = std::min(c.maybe[k], c.certain[k]);
}

Confidence from_lists(const Settings& config, const std::vector<float>& model_certain,
                      const std::vector<float>& model_maybe) {
  Confidence c;
  const std::string certain =
      pick(c.certain, config.certain_thresholds, model_certain, kDefaultCertainScore);
  const std::string maybe = pick(c.maybe, config.maybe_thresholds, model_maybe, kDefaultMaybeScore);
  c.source = certain == maybe ? certain : certain + "/" + maybe;
  clamp_maybe(c);
  return c;
}

}  // namespace

Confidence::Confidence() {
  certain.fill(kDefaultCertainScore);
  maybe.fill(kDefaultMaybeScore);
}

Certainty Confidence::of(int class_index, float score) const {
  if (class_index < 0 || class_index >= kNumClasses) return Certainty::unnamed;
  if (score > certain[class_index]) return Certainty::certain;
  if (score > maybe[class_index]) return Certainty::maybe;
  return Certainty::unnamed;
}

Confidence resolve_confidence(const Settings& config, const std::vector<float>& model_certain,
                              const std::vector<float>& model_maybe) {
  Confidence c = from_lists(config, model_certain, model_maybe);
  static std::atomic<bool> said{false};
  if (c.source.find("default") != std::string::npos && !said.exchange(true))
    log::warn(
        "guidance: the model's weights carry no score thresholds (metadata certain_thresholds / "
        "maybe_thresholds) and the config sets none: an object is certain above %.2f and maybe above "
        "%.2f, whatever its class",
        kDefaultCertainScore, kDefaultMaybeScore);
  return c;
}

// The config's thresholds (or the default) without a model: what ground-truth scenes use.
Confidence config_confidence(const Settings& config) { return from_lists(config, {}, {}); }

}  // namespace hida::guidance
