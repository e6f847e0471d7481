// The CAD furniture path: the OBJ / MTL / properties readers, meshes in the ray caster, and
// catalogue rooms built from Debian's Sweet Home 3D packages (skipped, naming them, when they are
// not installed; scripts/install-deps.sh installs them).
#include <gtest/gtest.h>

#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <set>

#include "hida/core/error.hpp"
#include "hida/core/labels.hpp"
#include "hida/sim/sim.hpp"
#include "run_command.hpp"
#include "sim/furniture.hpp"
#include "sim/geometry.hpp"

using namespace hida;
using namespace hida::sim;

namespace {

bool catalogue_installed() {
  return std::filesystem::exists("/usr/share/sweethome3d/sweethome3d.jar") &&
         std::filesystem::exists("/usr/share/sweethome3d/furniture");
}
bool in_ci() {
  const char* ci = std::getenv("CI");
  return ci && std::string(ci) == "true";
}
// Skips without the packages, except in CI (CI=true), which installs them: there it fails.
#define REQUIRE_CATALOGUE()                                                                              \
  if (!catalogue_installed()) {                                                                          \
    if (in_ci()) FAIL() << "sweethome3d and sweethome3d-furniture are not installed in CI";              \
    GTEST_SKIP()                                                                                         \
        << "Debian's sweethome3d and sweethome3d-furniture are not installed (scripts/install-deps.sh)"; \
  }

// A cube of side 2 centred on the origin, as an OBJ with quads (the fan must split them).
const char* kCubeObj = R"(# cube
mtllib cube.mtl
v -1 -1 -1
v 1 -1 -1
v 1 1 -1
v -1 1 -1
v -1 -1 1
v 1 -1 1
v 1 1 1
v -1 1 1
usemtl red
f 1 2 3 4
f 5 6 7 8
f 1 2 6 5
usemtl blue
f 2/1/1 3/2/1 7/3/1 6/4/1
f -5 -1 -4 -8
f 3 4 8 7
l 1 2
f 1 2
)";

}  // namespace

TEST(ObjReader, TriangulatesPolygonsAndGroupsByMaterial) {
  const ObjModel m = parse_obj(kCubeObj);
  ASSERT_EQ(m.vertices.size(), 8u);
  ASSERT_EQ(m.triangles_by_material.size(), 2u);
  EXPECT_EQ(m.triangles_by_material.at("red").size(), 6u);   // three quads
  EXPECT_EQ(m.triangles_by_material.at("blue").size(), 6u);  // the two-vertex face is no surface
  // Negative indices count back from the last vertex read: -5 is vertex 4 (0-based 3).
  EXPECT_EQ(m.triangles_by_material.at("blue")[2][0], 3u);
  EXPECT_EQ(m.material_libraries, std::vector<std::string>{"cube.mtl"});
}

TEST(ObjReader, MalformedInputNamesTheLine) {
  struct Case {
    const char* text;
    const char* says;
  };
  const Case cases[] = {
      {"v 0 0 0\nv 1 0 0\nf 1 2 3\n", "line 3"},
      {"v 0 0\n", "fewer than 3"},
      {"v 0 nan 0\n", "finite"},
      {"v 0 0 0\nf 1 x 1\n", "bad face index"},
      {"v 0 0 0\nf 0 1 1\n", "bad face index"},
      {"v 0 0 0\nv 0 0 0\nv 0 0 0\nf -4 1 2\n", "outside"},
  };
  for (const Case& c : cases) {
    try {
      parse_obj(c.text);
      ADD_FAILURE() << "accepted: " << c.text;
    } catch (const Error& e) {
      EXPECT_NE(std::string(e.what()).find(c.says), std::string::npos) << e.what();
    }
  }
}

TEST(MtlReader, ReadsDiffuseColourAndOpacity) {
  const auto m = parse_mtl(
      "newmtl red\nKd 0.8 0.1 0.1\nnewmtl glass\nKd 0.5 0.5 0.5\nd 0.2\nnewmtl veil\nTr 0.25\n");
  ASSERT_EQ(m.size(), 3u);
  EXPECT_FLOAT_EQ(m.at("red").diffuse[0], 0.8f);
  EXPECT_FLOAT_EQ(m.at("glass").opacity, 0.2f);
  EXPECT_FLOAT_EQ(m.at("veil").opacity, 0.75f);
  EXPECT_THROW(parse_mtl("newmtl a\nKd 1 1\n"), Error);
}

TEST(PropertiesReader, JavaEscapesAndContinuations) {
  const auto p =
      parse_properties("# comment\nname#1=Caf\\u00e9 table\nid#1 = eTeks#a\\\n  b\nwidth#1:40\n");
  EXPECT_EQ(p.at("name#1"), "Caf\xc3\xa9 table");
  EXPECT_EQ(p.at("id#1"), "eTeks#ab");
  EXPECT_EQ(p.at("width#1"), "40");
}

TEST(MeshParts, NormaliseToTheUnitFootprintWithTheFrontOnPlusX) {
  // A wedge in Sweet Home 3D's frame (y up, z front): 2 wide (x), 1 high (y), 4 deep (z), its
  // tall edge at the back (z = -2). In the object frame the front is +x, so the top must be
  // at -x.
  const ObjModel obj = parse_obj(
      "v -1 0 -2\nv 1 0 -2\nv 1 0 2\nv -1 0 2\nv -1 1 -2\nv 1 1 -2\n"
      "f 1 2 3 4\nf 1 2 6 5\nf 5 6 3 4\n");
  const auto parts = mesh_parts(obj, {}, {1, 0, 0, 0, 1, 0, 0, 0, 1});
  ASSERT_EQ(parts.size(), 1u);
  const MeshPart& p = parts[0];
  EXPECT_NEAR(p.center.z() - p.half.z(), 0.0, 1e-6);  // stands on z = 0
  EXPECT_NEAR(p.center.z() + p.half.z(), 1.0, 1e-6);  // one unit high
  EXPECT_NEAR(p.half.x(), 0.5, 1e-6);
  EXPECT_NEAR(p.half.y(), 0.5, 1e-6);
  float top_x = 0;
  for (const auto& v : p.mesh->vertices) {
    EXPECT_LE(v.cwiseAbs().maxCoeff(), 1.0f + 1e-6f);
    if (v.z() > 0.99f) top_x = v.x();
  }
  EXPECT_LT(top_x, -0.99f);
}

TEST(MeshRayCast, AMeshCubeRendersLikeABoxPrimitive) {
  const auto parts = mesh_parts(parse_obj(kCubeObj), {}, {1, 0, 0, 0, 1, 0, 0, 0, 1});
  ASSERT_EQ(parts.size(), 2u);
  Primitive box_prim;
  box_prim.center = {3, 0.2, 1.0};
  box_prim.half_extents = {0.4, 0.6, 0.5};
  box_prim.yaw = 0.3;
  box_prim.instance_id = 1;
  std::vector<Primitive> with_box{box_prim}, with_mesh;
  // The two material parts together make the whole cube; each is placed by its own box.
  for (const MeshPart& part : parts) {
    Primitive m = box_prim;
    m.shape = Primitive::Shape::mesh;
    m.mesh = part.mesh;
    const Eigen::Vector3d full = 2 * box_prim.half_extents;  // the cube's unit frame scaled up
    const Eigen::Vector3d local = (part.center - Eigen::Vector3d(0, 0, 0.5)).cwiseProduct(full);
    m.center = box_prim.center + Eigen::AngleAxisd(box_prim.yaw, Eigen::Vector3d::UnitZ()) * local;
    m.half_extents = part.half.cwiseProduct(full);
    with_mesh.push_back(m);
  }
  const Bvh a(with_box), b(with_mesh);
  int hits = 0;
  for (int i = 0; i < 400; ++i) {
    const float u = float(i % 20) / 19 - 0.5f, v = float(i / 20) / 19 - 0.5f;
    const Eigen::Vector3f o(0, 0, 1.0f), d = Eigen::Vector3f(1, u, v).normalized();
    RayHit ha, hb;
    const bool in_a = a.intersect(o, d, 0, 100, ha), in_b = b.intersect(o, d, 0, 100, hb);
    ASSERT_EQ(in_a, in_b) << "ray " << i << " " << ha.t << " " << hb.t;
    if (!in_a) continue;
    ++hits;
    EXPECT_NEAR(ha.t, hb.t, 1e-4f) << "ray " << i;
    EXPECT_GT(ha.normal.dot(hb.normal), 0.999f) << "ray " << i;
    EXPECT_TRUE(b.occluded(o, d, 0, hb.t + 0.01f));
    EXPECT_FALSE(b.occluded(o, d, 0, hb.t - 0.01f));
  }
  EXPECT_GT(hits, 40) << hits;
}

TEST(CatalogueRoom, SameLayoutWithCadFurnitureAndLabelledClutter) {
  REQUIRE_CATALOGUE();
  int meshes = 0, clutter = 0, cad_furniture = 0;
  for (uint64_t seed : {1000u, 1001u, 1003u}) {
    const Room proc = generate_room(seed, Furniture::procedural);
    const Room cad = generate_room(seed, Furniture::catalogue);
    // Furniture keeps its box: the layout is the procedural one, whatever stands in it.
    ASSERT_GE(cad.objects.size(), proc.objects.size());
    for (size_t i = 0; i < proc.objects.size(); ++i) {
      EXPECT_NEAR((cad.objects[i].center - proc.objects[i].center).norm(), 0.0, 1e-6)
          << seed << " " << i;
      EXPECT_NEAR((cad.objects[i].half_extents - proc.objects[i].half_extents).norm(), 0.0, 1e-6);
    }
    for (const Primitive& p : cad.primitives) {
      if (p.shape != Primitive::Shape::mesh) continue;
      ++meshes;
      ASSERT_TRUE(p.mesh);
      const RoomObject* o = cad.object(p.instance_id);
      ASSERT_TRUE(o);
      if (size_t(p.instance_id) > proc.objects.size()) {
        ++clutter;  // added objects are clutter: outside the benchmark, ignored by the losses
        EXPECT_LT(class_from_nyu40(o->nyu40_id), 0) << o->class_name;
      } else if (class_from_nyu40(o->nyu40_id) >= 0) {
        ++cad_furniture;
      }
    }
    // The same seed gives the same room.
    const Room again = generate_room(seed, Furniture::catalogue);
    ASSERT_EQ(again.primitives.size(), cad.primitives.size());
    for (size_t i = 0; i < cad.primitives.size(); ++i)
      EXPECT_EQ(again.primitives[i].center, cad.primitives[i].center);
  }
  EXPECT_GT(meshes, 30);
  EXPECT_GT(clutter, 5);
  EXPECT_GT(cad_furniture, 10);
}

TEST(CatalogueRoom, RendersAndSamplesItsMeshes) {
  REQUIRE_CATALOGUE();
  const Room room = generate_room(1003, Furniture::catalogue);
  const PointCloud samples = room.surface_samples(0.03);
  std::set<int> sampled;
  for (int id : samples.instance) sampled.insert(id);
  int mesh_objects = 0, sampled_mesh_objects = 0;
  std::set<int> mesh_ids;
  for (const Primitive& p : room.primitives)
    if (p.shape == Primitive::Shape::mesh) mesh_ids.insert(p.instance_id);
  for (int id : mesh_ids) ++mesh_objects, sampled_mesh_objects += sampled.count(id) ? 1 : 0;
  EXPECT_GT(mesh_objects, 10);
  EXPECT_GE(sampled_mesh_objects, mesh_objects * 9 / 10);
  // Every sample of a mesh object lies within its oriented box.
  for (size_t i = 0; i < samples.size(); ++i) {
    if (!mesh_ids.count(samples.instance[i])) continue;
    const RoomObject* o = room.object(samples.instance[i]);
    const Eigen::Vector3d d = samples.xyz[i].cast<double>() - o->center;
    const double c = std::cos(o->yaw), s = std::sin(o->yaw);
    const Eigen::Vector3d l(c * d.x() + s * d.y(), -s * d.x() + c * d.y(), d.z());
    ASSERT_TRUE((l.cwiseAbs() - o->half_extents).maxCoeff() < 0.01)
        << o->class_name << " " << l.transpose();
  }
}

TEST(CatalogueRoom, MissingPackagesAreNamed) {
  const std::string empty = std::string(HIDA_TEST_TMP) + "/no-sweethome3d";
  std::filesystem::create_directories(empty);
  const CommandResult r =
      run_command("HIDA_SWEETHOME3D_DIR=" + empty + " " + HIDA_EXE +
                  " sim --furniture catalogue --duration 0.1 --out " + empty + "/out");
  EXPECT_NE(r.code, 0);
  EXPECT_NE(r.output.find("sweethome3d-furniture"), std::string::npos) << r.output;
  EXPECT_NE(r.output.find("scripts/install-deps.sh"), std::string::npos) << r.output;
  EXPECT_EQ(r.output.find("terminate"), std::string::npos) << r.output;
}

TEST(CatalogueRoom, DamagedArchivesAreSkippedWithAWarning) {
  const std::string dir = std::string(HIDA_TEST_TMP) + "/damaged";
  std::filesystem::create_directories(dir);
  const std::string bad = dir + "/bad.sh3f";
  std::FILE* f = std::fopen(bad.c_str(), "wb");
  ASSERT_TRUE(f);
  std::fputs("PK\x03\x04 this is not a zip archive", f);
  std::fclose(f);
  const FurnitureCatalogue c({bad, dir + "/absent.sh3f"});
  EXPECT_TRUE(c.models().empty());
}
