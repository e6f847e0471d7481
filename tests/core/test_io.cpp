#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <csignal>
#include <sys/stat.h>
#include <sys/wait.h>
#include <unistd.h>

#include "hida/core/error.hpp"
#include "hida/core/files.hpp"
#include "hida/core/point_cloud.hpp"
#include "hida/core/pose.hpp"

using namespace hida;
namespace fs = std::filesystem;

static std::string tmp(const std::string& name) {
  fs::create_directories(HIDA_TEST_TMP);
  return std::string(HIDA_TEST_TMP) + "/" + name;
}

static PointCloud sample_cloud() {
  PointCloud c;
  for (int i = 0; i < 100; ++i) {
    c.xyz.emplace_back(i * 0.1f, -i * 0.2f, 1.5f);
    c.rgb.push_back({uint8_t(i), uint8_t(2 * i), 7});
    c.normals.emplace_back(0, 0, 1);
    c.semantic.push_back(i % 40);
    c.instance.push_back(i / 10);
  }
  return c;
}

TEST(Ply, BinaryRoundTripKeepsEveryArray) {
  const PointCloud c = sample_cloud();
  write_ply(tmp("a.ply"), c);
  const PointCloud r = read_ply(tmp("a.ply"));
  ASSERT_EQ(r.size(), c.size());
  EXPECT_EQ(r.xyz, c.xyz);
  EXPECT_EQ(r.rgb, c.rgb);
  EXPECT_EQ(r.normals, c.normals);
  EXPECT_EQ(r.semantic, c.semantic);
  EXPECT_EQ(r.instance, c.instance);
  EXPECT_TRUE(r.intensity.empty());
}

TEST(Ply, ReadsAsciiWithFacesAndScanNetNames) {
  std::ofstream(tmp("b.ply"))
      << "ply\nformat ascii 1.0\ncomment x\nelement vertex 2\n"
         "property float x\nproperty float y\nproperty float z\n"
         "property uchar red\nproperty uchar green\nproperty uchar blue\n"
         "property uchar alpha\nproperty ushort label\n"
         "element face 1\nproperty list uchar int vertex_indices\nend_header\n"
         "1 2 3 10 20 30 255 5\n4 5 6 1 2 3 255 7\n3 0 1 1\n";
  const PointCloud r = read_ply(tmp("b.ply"));
  ASSERT_EQ(r.size(), 2u);
  EXPECT_EQ(r.xyz[1], Eigen::Vector3f(4, 5, 6));
  EXPECT_EQ(r.rgb[0][1], 20);
  EXPECT_EQ(r.semantic[1], 7);
  EXPECT_TRUE(r.instance.empty());
}

TEST(Ply, TruncatedAndWrongFilesNameTheProblem) {
  write_ply(tmp("c.ply"), sample_cloud());
  const auto bytes = read_binary_file(tmp("c.ply"));
  {
    std::ofstream f(tmp("trunc.ply"), std::ios::binary);
    f.write(reinterpret_cast<const char*>(bytes.data()), std::streamsize(bytes.size() / 2));
  }
  try {
    read_ply(tmp("trunc.ply"));
    FAIL() << "no error";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("trunc.ply"), std::string::npos);
    EXPECT_NE(std::string(e.what()).find("too short"), std::string::npos) << e.what();
  }
  std::ofstream(tmp("magic.ply")) << "plx\n";
  EXPECT_THROW(read_ply(tmp("magic.ply")), Error);
  std::ofstream(tmp("hdr.ply")) << "ply\nformat binary_big_endian 1.0\nend_header\n";
  EXPECT_THROW(read_ply(tmp("hdr.ply")), Error);
  std::ofstream(tmp("huge.ply"))
      << "ply\nformat binary_little_endian 1.0\nelement vertex 4000000000\n"
         "property float x\nproperty float y\nproperty float z\nend_header\n";
  EXPECT_THROW(read_ply(tmp("huge.ply")), Error);
  EXPECT_THROW(read_ply(tmp("does-not-exist.ply")), Error);
}

TEST(Trajectory, TumRoundTrip) {
  std::vector<Pose> poses(3);
  for (int i = 0; i < 3; ++i) {
    poses[i].timestamp = 1305031102.175304 + i;
    poses[i].world_from_sensor.linear() =
        Eigen::AngleAxisd(0.3 * i, Eigen::Vector3d(0.2, 1, 0.1).normalized()).toRotationMatrix();
    poses[i].world_from_sensor.translation() = Eigen::Vector3d(i, 2 * i, -0.5);
  }
  write_tum_trajectory(tmp("t.txt"), poses);
  const auto r = read_tum_trajectory(tmp("t.txt"));
  ASSERT_EQ(r.size(), 3u);
  for (int i = 0; i < 3; ++i) {
    EXPECT_NEAR(r[i].timestamp, poses[i].timestamp, 1e-6);
    EXPECT_TRUE(r[i].world_from_sensor.isApprox(poses[i].world_from_sensor, 1e-6));
  }
}

TEST(Trajectory, MalformedLineIsNamed) {
  std::ofstream(tmp("bad.txt")) << "# c\n1 2 3 4 0 0 0 1\n2 2 3 four 0 0 0 1\n";
  try {
    read_tum_trajectory(tmp("bad.txt"));
    FAIL();
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("bad.txt:3"), std::string::npos) << e.what();
  }
}

TEST(Files, FailedAtomicWriteLeavesTheOldFile) {
  write_text_file_atomically(tmp("keep.txt"), "old");
  EXPECT_THROW(write_file_atomically(tmp("keep.txt"), [](std::FILE*) { fail("disk full"); }),
               Error);
  EXPECT_EQ(read_text_file(tmp("keep.txt")), "old");
  for (const auto& e : fs::directory_iterator(HIDA_TEST_TMP))
    EXPECT_EQ(e.path().filename().string().find("keep.txt.tmp"), std::string::npos) << e.path();
  EXPECT_THROW(write_text_file_atomically("/nonexistent-dir/x.txt", "x"), Error);
}

namespace {

// Runs read_ply(path) in a child process and returns its error text, or why there is none: a
// reader that loops over a count from the header must fail this test rather than hang it.
std::string ply_error_within(const std::string& path, int seconds) {
  int fds[2];
  if (::pipe(fds) != 0) return "pipe failed";
  const pid_t pid = ::fork();
  if (pid == 0) {
    ::close(fds[0]);
    std::string out = "no error";
    try {
      read_ply(path);
    } catch (const std::exception& e) { out = std::string("error: ") + e.what(); }
    [[maybe_unused]] auto n = ::write(fds[1], out.data(), out.size());
    ::_exit(0);
  }
  ::close(fds[1]);
  std::string out;
  for (int waited_ms = 0; waited_ms < seconds * 1000; waited_ms += 20) {
    if (::waitpid(pid, nullptr, WNOHANG) == pid) {
      char buf[4096];
      for (ssize_t n; (n = ::read(fds[0], buf, sizeof buf)) > 0;) out.append(buf, size_t(n));
      ::close(fds[0]);
      return out;
    }
    ::usleep(20000);
  }
  ::kill(pid, SIGKILL);
  ::waitpid(pid, nullptr, 0);
  ::close(fds[0]);
  return "still reading after " + std::to_string(seconds) + " s";
}

}  // namespace

TEST(Ply, HeaderCountsTheFileCannotHoldAreRefusedAtOnce) {
  // 10^18 faces without properties before the vertices: once skipped one by one, forever.
  std::ofstream(tmp("faces.ply"))
      << "ply\nformat binary_little_endian 1.0\nelement face 1000000000000000000\n"
         "element vertex 1\nproperty float x\nproperty float y\nproperty float z\n"
         "end_header\n"
      << std::string(12, '\0');
  const std::string faces = ply_error_within(tmp("faces.ply"), 10);
  EXPECT_EQ(faces, "no error");
  // 10^18 faces with a list property: refused by count, not read until the body runs out.
  std::ofstream(tmp("listfaces.ply"))
      << "ply\nformat ascii 1.0\nelement face 1000000000000000000\n"
         "property list uchar int vertex_indices\nelement vertex 1\n"
         "property float x\nproperty float y\nproperty float z\nend_header\n3 0 0 0\n";
  const std::string list = ply_error_within(tmp("listfaces.ply"), 10);
  EXPECT_NE(list.find("listfaces.ply: header says 1000000000000000000 face elements"),
            std::string::npos)
      << list;
  // 2^62 vertices: the byte count overflows size_t; the check must not.
  std::ofstream(tmp("2e62.ply"))
      << "ply\nformat binary_little_endian 1.0\nelement vertex 4611686018427387904\n"
         "property float x\nproperty float y\nproperty float z\nproperty float w\n"
         "end_header\n"
      << std::string(64, '\0');
  const std::string big = ply_error_within(tmp("2e62.ply"), 10);
  EXPECT_NE(big.find("2e62.ply: header says 4611686018427387904 vertex elements"),
            std::string::npos)
      << big;
  // An ASCII body claiming more points than its bytes can spell (two bytes a value at least).
  std::ofstream(tmp("claims.ply"))
      << "ply\nformat ascii 1.0\nelement vertex 1000\nproperty float x\n"
         "property float y\nproperty float z\nend_header\n"
      << std::string(1000, '1');
  const std::string claims = ply_error_within(tmp("claims.ply"), 10);
  EXPECT_NE(claims.find("claims.ply: header says 1000 vertex elements"), std::string::npos)
      << claims;
}

TEST(Files, OnlyRegularFilesOfBoundedSizeAreRead) {
  const std::string zero = tmp("zero.raw");
  fs::remove(zero);
  fs::create_symlink("/dev/zero", zero);
  try {
    read_binary_file(zero);
    FAIL() << "/dev/zero was read";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("zero.raw: not a regular file"), std::string::npos)
        << e.what();
  }
  // Every reader goes through it: a trajectory (once read line by line with no bound) too.
  try {
    read_tum_trajectory(zero);
    FAIL() << "/dev/zero was read as a trajectory";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("zero.raw: not a regular file"), std::string::npos)
        << e.what();
  }
  std::ofstream(tmp("ten.bin")) << "0123456789";
  EXPECT_EQ(read_binary_file(tmp("ten.bin"), 10).size(), 10u);
  try {
    read_binary_file(tmp("ten.bin"), 9);
    FAIL() << "the bound was not applied";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("ten.bin: 10 bytes, more than the 9"), std::string::npos)
        << e.what();
  }
}

TEST(Files, AtomicWritesGetTheModeTheUmaskAllows) {
  // systemd's UMask=0027 for the service: saved scans must not become world-readable.
  const mode_t old = ::umask(027);
  write_text_file_atomically(tmp("masked.txt"), "x");
  ::umask(old);
  struct stat st {};
  ASSERT_EQ(::stat(tmp("masked.txt").c_str(), &st), 0);
  EXPECT_EQ(st.st_mode & 0777, 0640u);
}
