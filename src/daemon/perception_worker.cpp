#include "perception_worker.hpp"

#include <algorithm>
#include <cmath>

#include "hida/core/error.hpp"
#include "hida/core/files.hpp"
#include "hida/core/labels.hpp"
#include "hida/core/log.hpp"
#include "hida/wording/wording.hpp"

namespace hida::daemon {

using namespace std::chrono_literals;

namespace {

// One forward pass on a small cube of points: weights that load but give NaN or infinite
// outputs (a damaged or badly trained file) would fail every scan, so they are refused here.
void check_model_outputs(const nn::Model& model, const std::string& path) {
  std::vector<Eigen::Vector3f> xyz;
  for (int i = 0; i < 8; ++i)
    for (int j = 0; j < 8; ++j)
      for (int k = 0; k < 8; ++k)
        xyz.emplace_back(0.1f * float(i), 0.1f * float(j), 0.1f * float(k));
  const nn::PointOutputs out = model.forward(xyz, {});
  auto finite = [](const std::vector<float>& v) {
    return std::all_of(v.begin(), v.end(), [](float x) { return std::isfinite(x); });
  };
  if (!finite(out.semantic_logits) || !finite(out.offsets) || !finite(out.features))
    fail("%s: the model gives non-finite outputs (NaN or infinite weights); not used",
         path.c_str());
}

// A box-shaped room, 4 x 5 x 2.5 m, with two boxes on its floor, sampled every 1.5 cm: more
// points than perception keeps (the downsampling runs too), a floor to find and objects to
// cluster and score.
PointCloud warm_up_room() {
  PointCloud room;
  auto face = [&](Eigen::Vector3f origin, Eigen::Vector3f u, Eigen::Vector3f v,
                  std::array<uint8_t, 3> rgb) {
    const float step = 0.015f;
    for (float a = 0; a < u.norm(); a += step)
      for (float b = 0; b < v.norm(); b += step) {
        room.xyz.push_back(origin + a * u.normalized() + b * v.normalized());
        room.rgb.push_back(rgb);
      }
  };
  const Eigen::Vector3f x = Eigen::Vector3f::UnitX(), y = Eigen::Vector3f::UnitY(),
                        z = Eigen::Vector3f::UnitZ();
  face({0, 0, 0}, 4 * x, 5 * y, {150, 120, 90});  // floor
  for (const auto& [o, u] : {std::pair{Eigen::Vector3f(0, 0, 0), 4 * x},
                             {Eigen::Vector3f(0, 5, 0), 4 * x},
                             {Eigen::Vector3f(0, 0, 0), 5 * y},
                             {Eigen::Vector3f(4, 0, 0), 5 * y}})
    face(o, u, 2.5f * z, {220, 220, 210});  // walls
  for (const Eigen::Vector3f& corner : {Eigen::Vector3f(1, 1, 0), Eigen::Vector3f(2.5f, 3, 0)}) {
    const Eigen::Vector3f size(0.8f, 0.6f, 0.75f);  // a table-sized box: its top and four sides
    face(corner + size.z() * z, size.x() * x, size.y() * y, {90, 60, 40});
    face(corner, size.x() * x, size.z() * z, {90, 60, 40});
    face(corner + size.y() * y, size.x() * x, size.z() * z, {90, 60, 40});
    face(corner, size.y() * y, size.z() * z, {90, 60, 40});
    face(corner + size.x() * x, size.y() * y, size.z() * z, {90, 60, 40});
  }
  return room;
}

}  // namespace

LoadedModel load_model(const perception::Settings& settings) {
  const std::string path = resolve_data_path(settings.model);
  auto model = std::make_shared<const nn::Model>(nn::Model::load(path, settings.threads));
  check_model_outputs(*model, path);
  log::notice("perception: model %s (%s)", path.c_str(), model->architecture().c_str());
  return {model, model->architecture()};
}

void warm_up(const nn::Model& model, const perception::Settings& settings) {
  const auto t0 = Clock::now();
  try {
    const PointCloud room = warm_up_room();
    const perception::Segmentation seg = perception::segment(room, &model, settings);
    log::info("perception: warmed up on a built-in room (%zu points, %zu instances) in %.2f s",
              room.size(), seg.instances.size(),
              std::chrono::duration<double>(Clock::now() - t0).count());
  } catch (const std::exception& e) {
    log::warn("perception: warm-up failed (the first scan will take longer): %s", e.what());
  }
}

PerceptionWorker::PerceptionWorker(ScanArchive& archive, Hooks hooks,
                                   std::shared_ptr<const nn::Model> warmed)
    : archive_(archive),
      hooks_(std::move(hooks)),
      thread_([this, warmed](std::stop_token s) { loop(s, warmed); }) {}

PerceptionWorker::~PerceptionWorker() {
  jobs_.close();
  thread_.request_stop();
  thread_.join();
  // A scan still queued at shutdown is saved as it is; the next start can segment it offline.
  while (auto job = jobs_.try_pop())
    archive_.save_unprocessed(*job, "the daemon stopped before segmenting it");
}

std::shared_ptr<const Scene> PerceptionWorker::scene() const {
  std::lock_guard lock(scene_mutex_);
  return scene_;
}

std::optional<int> PerceptionWorker::saved_id(const Scene* scene) const {
  std::lock_guard lock(scene_mutex_);
  if (!scene || scene != saved_scene_.lock().get()) return std::nullopt;
  return saved_scan_.load();
}

void PerceptionWorker::loop(std::stop_token stop, std::shared_ptr<const nn::Model> warmed) {
  while (!stop.stop_requested()) {
    beat_.beat();
    if (const auto model = hooks_.model(); model && model != warmed) {  // reloaded (SIGHUP)
      warm_up(*model, hooks_.config().perception);
      warmed = model;
      continue;
    }
    auto job = jobs_.pop(100ms);
    if (!job) continue;
    const log::ScanScope scope(job->scan);
    busy_ = true;
    try {
      process(*job);
    } catch (const std::exception& e) {
      log::error("perception: %s", e.what());
      hooks_.result(false, wording::kScanNotProcessed);
    }
    busy_ = false;
  }
}

void PerceptionWorker::process(const MapJob& job) {
  auto scene = std::make_shared<Scene>();
  const Config config = hooks_.config();
  const auto model = hooks_.model();
  // Gravity in the map frame: -z when the tracker aligned the map with the accelerometer,
  // else the first camera's +y (optical frames point y down; the wearer starts upright).
  const Eigen::Vector3d down =
      job.gravity_aligned || job.trajectory.empty()
          ? Eigen::Vector3d(0, 0, -1)
          : Eigen::Vector3d(job.trajectory.front().world_from_sensor.linear() *
                            Eigen::Vector3d::UnitY());
  scene->segmentation = perception::segment(job.map, model.get(), config.perception, &down);
  scene->recognised = model != nullptr;
  scene->scan = job.scan;
  const auto& seg = scene->segmentation;
  const auto t0 = Clock::now();
  // The model's own score thresholds (its metadata) unless the config overrides them.
  const guidance::Confidence confidence =
      model ? guidance::resolve_confidence(config.guidance, model->certain_thresholds(),
                                           model->maybe_thresholds())
            : guidance::Confidence();
  scene->model = guidance::build_scene(
      seg.cloud, seg.instances, seg.floor_from_map * job.scan_origin, config.guidance, confidence);
  const double scene_s = std::chrono::duration<double>(Clock::now() - t0).count();
  log::notice(
      "perception: PRE %.3f s, BB %.3f s, CL %.3f s, S&P %.3f s, scene %.3f s; %zu instances",
      seg.timing.pre_s, seg.timing.backbone_s, seg.timing.cluster_s, seg.timing.score_nms_s,
      scene_s, seg.instances.size());
  for (const Instance& i : seg.instances)
    log::info("perception: %s score %.2f, %zu points",
              std::string(kClasses[size_t(i.class_index)].name).c_str(), i.score, i.points.size());
  {
    std::lock_guard lock(scene_mutex_);
    scene_ = scene;
  }
  // Speak first, save after: the wearer should not wait for the disk.
  hooks_.result(
      true,
      wording::scan_ready(  // what is certain, around where the wearer stands now
          scene->recognised ? wording::summary_words(scene->model, wearer_at_end(seg, job)) : ""));
  if (const auto id = archive_.save_scene(*scene, job, config.guidance.range_m)) {
    std::lock_guard lock(scene_mutex_);
    saved_scan_ = *id;
    saved_scene_ = scene;
  }
}

}  // namespace hida::daemon
