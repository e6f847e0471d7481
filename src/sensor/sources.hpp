// The concrete sources behind open_source() (internal to the module; tests include it).
#pragma once

#include <memory>
#include <string>

#include "hida/sensor/sensor.hpp"

namespace hida::sensor {

// TUM RGB-D / simulator folder (depth.txt [+ rgb.txt, imu.txt, intrinsics.json]), or an
// Open3D/Redwood-style folder (depth/ + color/|image/, optional rgbd.match) such as ICL-NUIM.
std::unique_ptr<FrameSource> open_tum_folder(const std::string& dir);
std::unique_ptr<FrameSource> open_bag_file(const std::string& path);
std::unique_ptr<FrameSource> open_sens_file(const std::string& path);
// "live"/"auto" (first RealSense found), "l515" or "d400".
std::unique_ptr<FrameSource> open_camera(const std::string& which, const CameraOptions& options);

// Plays `source` at its recorded rate: a frame is returned when its time (relative to the
// first frame) has come on the steady clock; earlier reads wait up to their timeout.
std::unique_ptr<FrameSource> pace_in_real_time(std::unique_ptr<FrameSource> source);

// Default TUM intrinsics by freiburg id (1, 2, 3); 0 = OpenNI/PrimeSense default.
CameraIntrinsics tum_intrinsics(int freiburg_id);

}  // namespace hida::sensor
