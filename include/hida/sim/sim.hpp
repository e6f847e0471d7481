// A simulated Intel RealSense L515 scanning procedurally furnished rooms, with exact ground
// truth: labelled geometry, camera poses, IMU, per-pixel instance ids.
//
// World frame: z up, floor at z = 0, metres. Rooms are made of primitives (upright boxes,
// vertical cylinders, and triangle meshes of real CAD furniture from Sweet Home 3D's catalogues)
// that each carry an NYU40 semantic id and an instance id. Every labelled
// thing in a room (walls, floor and ceiling included) is a RoomObject with an oriented box.
// Everything is a pure function of the seed: same seed, same bytes.
#pragma once

#include <array>
#include <cstdint>
#include <functional>
#include <memory>
#include <string>
#include <vector>
#include <Eigen/Geometry>

#include "hida/core/frame.hpp"
#include "hida/core/intrinsics.hpp"
#include "hida/core/point_cloud.hpp"
#include "hida/core/pose.hpp"

namespace hida::sim {

inline constexpr int32_t kNyuWall = 1, kNyuFloor = 2, kNyuCeiling = 22;

// A triangle surface in its primitive's own frame, metres. Seen from both sides.
struct TriangleMesh {
  std::vector<Eigen::Vector3f> vertices;
  std::vector<std::array<uint32_t, 3>> triangles;  // indices into vertices
};

// One labelled solid. Boxes: centre, half extents in the primitive's own frame, rotated by
// `yaw` about +z. Cylinders are vertical: half_extents = (radius, radius, half height). Meshes:
// `mesh` in the primitive's frame, whose vertices lie within +-half_extents.
struct Primitive {
  enum class Shape : uint8_t { box, cylinder, mesh };
  Shape shape = Shape::box;
  Eigen::Vector3d center = Eigen::Vector3d::Zero();
  Eigen::Vector3d half_extents = Eigen::Vector3d::Zero();
  double yaw = 0;
  int instance_id = 0;
  int32_t nyu40_id = 0;
  std::array<uint8_t, 3> albedo{180, 180, 180};  // colour camera
  float ir_reflectivity = 0.7f;  // at the laser's wavelength; dark surfaces return less
  bool specular = false;         // glass, polished metal: returns only near normal incidence
  std::shared_ptr<const TriangleMesh> mesh;  // Shape::mesh only; shared by every copy of a model
};

// A labelled object (or wall / floor / ceiling) and its oriented bounding box.
struct RoomObject {
  int instance_id = 0;
  int32_t nyu40_id = 0;
  std::string class_name;  // ScanNet label ("chair", "shower curtain", "wall", "ceiling", ...)
  Eigen::Vector3d center = Eigen::Vector3d::Zero();
  Eigen::Vector3d half_extents = Eigen::Vector3d::Zero();  // in the box frame
  double yaw = 0;                                          // box frame about +z
};

struct Room {
  std::string kind;                        // "bedroom", "living room", "office", ...
  std::vector<Eigen::Vector2d> footprint;  // inner wall polygon, counter-clockwise
  double ceiling_height = 2.6;
  std::vector<Primitive> primitives;
  std::vector<RoomObject> objects;                            // one per instance id, ascending ids
  Eigen::Isometry3d doorway = Eigen::Isometry3d::Identity();  // floor level, x into the room
  std::vector<int> sunlit_windows;              // instance ids of windows with sun behind them
  std::array<float, 3> white_balance{1, 1, 1};  // colour-camera gains under the room's light

  bool contains_xy(const Eigen::Vector2d& p) const;  // inside the footprint polygon
  const RoomObject* object(int instance_id) const;   // null if none
  Eigen::AlignedBox3d bounds() const;                // of every primitive
  // The visible surface, sampled on a grid of `spacing` metres, with semantic (NYU40) and
  // instance per point. Faces inside other solids or outside the room are left out.
  PointCloud surface_samples(double spacing) const;
};

// Where a room's furniture comes from. `catalogue`: most of it from the CAD models of Debian's
// sweethome3d and sweethome3d-furniture packages (scaled to the sizes the room asks for, with
// their materials' colours jittered per instance), clutter from the same catalogues on tops and
// floors, some procedural designs kept; throws hida::Error naming the packages when they are
// missing. `procedural`: boxes and cylinders only, no packages needed.
enum class Furniture : uint8_t { procedural, catalogue };

// A furnished room of a random kind (bathroom, bedroom, kitchen, living room, office; with
// catalogue furniture also studios that mix a bedroom, a living room and a kitchen),
// rectangular or L-shaped, 2.5–9 m across.
Room generate_room(uint64_t seed, Furniture furniture = Furniture::procedural);

// L515 depth intrinsics for 640x480 or 1024x768 (70 x 55 degree field of view).
// Throws hida::Error for any other size.
CameraIntrinsics l515_intrinsics(int width, int height);
// One-sigma range noise of the simulated L515 at `depth_m` on a bright surface seen head-on.
double l515_noise_sigma(double depth_m);
inline constexpr double kL515MinRange = 0.25, kL515MaxRange = 9.0;
inline constexpr float kL515DepthUnit = 0.00025f;

// Ray-casts one camera view of a room.
class Renderer {
 public:
  Renderer(const Room& room, const CameraIntrinsics& intrinsics);
  ~Renderer();
  Renderer(const Renderer&) = delete;
  Renderer& operator=(const Renderer&) = delete;

  // Fills `frame` (depth in L515 units, rgb, intrinsics; timestamp/sequence untouched) and
  // `instance` (width*height, 0 = nothing hit). With `noise`, applies the L515 faults (range
  // noise, grazing/dark/specular dropout, flying pixels, sunlight dropout) drawn from
  // `noise_key`; without, depth is exact up to quantisation. Thread-safe (const).
  void render(const Eigen::Isometry3d& world_from_camera, bool noise, uint64_t noise_key,
              DepthFrame& frame, std::vector<uint16_t>& instance) const;
  // Nearest hit along a world ray: distance along `dir` (unit), or a negative value if none.
  double cast(const Eigen::Vector3d& origin, const Eigen::Vector3d& dir,
              int* instance_id = nullptr) const;

 private:
  struct Impl;
  Impl* impl_;
};

struct SimOptions {
  uint64_t seed = 1;
  std::string path = "spin";  // "spin" (turn on the spot at the doorway) | "walk"
  int width = 640, height = 480;
  double duration_s = 20, fps = 30;
  bool noise = true;
  int threads = 0;  // 0 = one per core
  Furniture furniture = Furniture::procedural;
};

struct Recording {
  SimOptions options;  // what produced it
  Room room;
  CameraIntrinsics intrinsics;
  std::vector<DepthFrame> frames;  // with rgb; timestamps from 0
  std::vector<ImuSample> imu;      // 200 Hz, camera optical frame (like LRS after its axis flip)
  std::vector<Pose> groundtruth;   // one per frame, world_from_camera
  std::vector<std::vector<uint16_t>> instance_images;  // per frame, 0 = none
};

// Throws hida::Error for a bad path, resolution, duration or fps.
void validate(const SimOptions&);

// The wearer's camera poses (world_from_camera) at frame times k / fps, and the IMU at 200 Hz.
struct Motion {
  std::vector<Pose> camera;
  std::vector<ImuSample> imu;
};
Motion make_motion(const Room& room, const SimOptions& options);

Recording simulate(const SimOptions&);

// Labelled map fused from the recording's frames with ground-truth poses, voxel-downsampled:
// what a perfect tracker would hand to perception (noise, holes and partial views included).
// Uses every frame at up to 6 Hz, every second pixel; per voxel the centroid, mean colour and
// the majority instance (its NYU40 id as semantic).
PointCloud fuse_ground_truth(const Recording&, double voxel_m);

// TUM folder + room files: depth/*.png (16-bit, 1/5000 m), rgb/*.png, depth.txt, rgb.txt,
// groundtruth.txt, imu.txt, intrinsics.json, room.ply (surface_samples at 2 cm),
// scan.ply (fuse_ground_truth at 2 cm), objects.json. Creates `dir`.
void write_recording(const Recording&, const std::string& dir);

// simulate() + write_recording() with bounded memory (frames are written as they are
// rendered); the files are byte-identical to write_recording(simulate(options), dir).
// `frame_written` is called once per frame, from the rendering threads.
void simulate_to_folder(const SimOptions&, const std::string& dir,
                        const std::function<void()>& frame_written = {});

}  // namespace hida::sim
