// Any text a recogniser or a typed command may hand guidance: parse it, look the name up, and
// phrase the answer; nothing may crash and brief answers must stay within their budget.
#include <cstdlib>
#include <string>

#include "guidance/synthetic.hpp"
#include "hida/guidance/guidance.hpp"
#include "hida/wording/wording.hpp"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  using namespace hida::guidance;
  using namespace hida::wording;
  static const SceneModel scene = [] {
    hida::PointCloud cloud;
    synthetic::add_floor(cloud, {-2, -2}, {2, 2}, 0.05);
    synthetic::Box chair;
    chair.center = {1.2, 0.3};
    chair.instance_id = 1;
    synthetic::add_box(cloud, chair, 0.03);
    return build_scene(cloud, hida::instances_from_labels(cloud), Eigen::Vector3d::Zero(), {});
  }();
  const std::string text(reinterpret_cast<const char*>(data), size);
  const Request r = parse_request(text);
  class_from_spoken(text);
  const FindReport found =
      find_object(scene, {0, 0, 0}, r.kind == Request::Kind::find ? r.name : text);
  for (const Sentence& s : describe(scene, found, {Directions::clock}))
    if (count_words(s.brief) > word_budget(Verbosity::brief)) std::abort();
  return 0;
}
