// Real CAD furniture for the simulator: Sweet Home 3D's catalogues as Debian installs them
// (sweethome3d.jar and sweethome3d-furniture's .sh3f libraries, all zip archives of OBJ + MTL
// models with a Java-properties index), labelled with NYU40 ids by furniture_labels.inc.
//
// Frames. A model's parts are normalised the way Sweet Home 3D sizes a piece: its bounding box,
// after the catalogue's modelRotation, is the unit footprint [-0.5, 0.5]^2 standing on z = 0 and
// one unit high, so that scaling by (depth, width, height) in metres gives the piece at that
// size. Axes are the simulator's object frame: +x the front (Sweet Home 3D's +z), +y its +x,
// +z up (its +y). Each part's mesh is further normalised to its own box, [-1, 1]^3, so that one
// mesh serves every size a room asks for (a primitive's half extents scale it).
#pragma once

#include <array>
#include <cstdint>
#include <map>
#include <memory>
#include <mutex>
#include <string>
#include <string_view>
#include <vector>
#include <Eigen/Core>

#include "hida/sim/sim.hpp"

namespace hida::sim {

// ---- readers (each throws hida::Error naming the line and the problem) ----------------------

struct ObjMaterial {
  std::array<float, 3> diffuse{0.7f, 0.7f, 0.7f};  // Kd, linear 0..1
  float opacity = 1;                               // d (or 1 - Tr)
};

// Triangles of one OBJ file grouped by material name (fans of its polygons).
struct ObjModel {
  std::vector<Eigen::Vector3f> vertices;
  std::map<std::string, std::vector<std::array<uint32_t, 3>>> triangles_by_material;
  std::vector<std::string> material_libraries;  // mtllib names, relative to the OBJ's folder
};
ObjModel parse_obj(std::string_view text);
std::map<std::string, ObjMaterial> parse_mtl(std::string_view text);
// Java .properties (ISO-8859-1, \uXXXX escapes, continuation lines).
std::map<std::string, std::string> parse_properties(std::string_view text);

// ---- the catalogue ------------------------------------------------------------------------

struct FurnitureModel {
  std::string archive;       // path of the .jar / .sh3f
  std::string id, name;      // catalogue id and English name
  std::string obj_path;      // inside the archive, no leading '/'
  std::string raw_category;  // ScanNet's raw category it was labelled as
  int32_t nyu40 = 40;
  Eigen::Vector3d size_m =
      Eigen::Vector3d::Ones();  // catalogue size: depth (x), width (y), height (z)
  double elevation_m = 0;       // catalogue drop height above the floor
  std::array<float, 9> rotation{1, 0, 0, 0, 1, 0, 0, 0, 1};  // modelRotation, row-major
};

struct MeshPart {  // one material of a model, in the normalised frames above
  std::shared_ptr<const TriangleMesh> mesh;  // vertices in [-1, 1]^3
  Eigen::Vector3d center, half;              // the part's box in the model's unit frame
  ObjMaterial material;
};

class FurnitureCatalogue {
 public:
  // The catalogues under /usr/share/sweethome3d (or $HIDA_SWEETHOME3D_DIR). Throws hida::Error
  // naming the packages and scripts/install-deps.sh when they are not installed.
  static const FurnitureCatalogue& installed();
  // Reads the index of each archive; an unreadable archive or entry is skipped with a warning.
  explicit FurnitureCatalogue(const std::vector<std::string>& archives);

  const std::vector<FurnitureModel>& models() const { return models_; }
  std::vector<const FurnitureModel*> with_nyu40(int32_t nyu40) const;
  // The model's parts, read on first use and kept; empty (with one warning) when its OBJ or
  // MTL is missing or malformed. Thread-safe.
  std::shared_ptr<const std::vector<MeshPart>> parts(const FurnitureModel& model) const;

 private:
  std::vector<FurnitureModel> models_;
  mutable std::mutex mutex_;
  mutable std::map<const FurnitureModel*, std::shared_ptr<const std::vector<MeshPart>>> parts_;
};

// Normalises an OBJ model's material groups into MeshParts (exposed for tests and fuzzing).
std::vector<MeshPart> mesh_parts(const ObjModel& obj,
                                 const std::map<std::string, ObjMaterial>& materials,
                                 const std::array<float, 9>& rotation);

}  // namespace hida::sim
