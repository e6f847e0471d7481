#include <gtest/gtest.h>

#include "hida/core/instance.hpp"
#include "hida/core/intrinsics.hpp"
#include "hida/core/labels.hpp"

using namespace hida;

static CameraIntrinsics l515_640() {
  CameraIntrinsics k;
  k.width = 640, k.height = 480, k.fx = 460.5, k.fy = 460.7, k.cx = 319.3, k.cy = 245.1;
  return k;
}

TEST(Intrinsics, ProjectInvertsBackProject) {
  for (auto model :
       {CameraIntrinsics::Distortion::none, CameraIntrinsics::Distortion::brown_conrady,
        CameraIntrinsics::Distortion::inverse_brown_conrady}) {
    CameraIntrinsics k = l515_640();
    k.distortion = model;
    k.coeffs = {0.12, -0.25, 0.001, -0.002, 0.08};
    for (double u : {0.0, 100.5, 319.3, 639.0})
      for (double v : {0.0, 240.0, 479.0}) {
        const Eigen::Vector3d p = k.back_project(u, v, 2.5);
        EXPECT_NEAR(p.z(), 2.5, 1e-12);
        const Eigen::Vector2d uv = k.project(p);
        EXPECT_NEAR(uv.x(), u, 1e-3) << int(model);
        EXPECT_NEAR(uv.y(), v, 1e-3) << int(model);
      }
  }
}

TEST(Intrinsics, PrincipalPointBackProjectsOntoTheAxis) {
  const CameraIntrinsics k = l515_640();
  const Eigen::Vector3d p = k.back_project(k.cx, k.cy, 3.0);
  EXPECT_NEAR(p.x(), 0, 1e-12);
  EXPECT_NEAR(p.y(), 0, 1e-12);
  EXPECT_TRUE(k.project({0, 0, -1}).hasNaN());
}

TEST(Intrinsics, ScaledKeepsRaysThroughPixelCentres) {
  const CameraIntrinsics k = l515_640();
  const CameraIntrinsics h = k.scaled(0.5);
  EXPECT_EQ(h.width, 320);
  // Pixel (2u+0.5, 2v+0.5) at full resolution is the centre of the 2x2 block of (u, v).
  const Eigen::Vector3d a = k.back_project(2 * 10 + 0.5, 2 * 20 + 0.5, 1);
  const Eigen::Vector3d b = h.back_project(10, 20, 1);
  EXPECT_NEAR((a - b).norm(), 0, 1e-12);
}

TEST(Labels, BenchmarkClassesAndNames) {
  EXPECT_EQ(class_from_nyu40(5), 4);  // chair
  EXPECT_EQ(kClasses[4].name, "chair");
  EXPECT_EQ(class_from_nyu40(13), -1);  // blinds: not a benchmark class
  EXPECT_EQ(class_from_name("Shower_Curtain"), 15);
  EXPECT_EQ(class_from_name("other furniture"), 19);
  EXPECT_FALSE(class_from_name("spaceship"));
  EXPECT_FALSE(is_instance_class(0));
  EXPECT_FALSE(is_instance_class(1));
  EXPECT_TRUE(is_instance_class(2));
}

TEST(Instances, FromLabelsTakesTheMajorityClassAndSkipsStuff) {
  PointCloud c;
  auto add = [&](int sem, int inst) {
    c.xyz.emplace_back(0, 0, 0);
    c.semantic.push_back(sem);
    c.instance.push_back(inst);
  };
  for (int i = 0; i < 5; ++i) add(5, 7);  // chair
  add(7, 7);                              // one stray table label inside the chair
  for (int i = 0; i < 3; ++i) add(1, 2);  // a wall instance: not an object
  add(5, 0);                              // unlabelled
  const auto inst = instances_from_labels(c);
  ASSERT_EQ(inst.size(), 1u);
  EXPECT_EQ(inst[0].class_index, 4);
  EXPECT_EQ(inst[0].points.size(), 6u);
}
