// `hida net` end to end: weights + cloud in, an .npz numpy can read out, matching the reference;
// bad input gives a clear error and exit code 1.
#include <zlib.h>

#include <cstdio>
#include <cstring>
#include <filesystem>

#include "fixture.hpp"
#include "hida/core/files.hpp"
#include "hida/core/point_cloud.hpp"
#include "nn/npz.hpp"

namespace hida::nn {
namespace {

int run(const std::string& args, std::string* output = nullptr) {
  const std::string cmd = std::string(HIDA_EXE) + " net " + args + " 2>&1";
  FILE* p = popen(cmd.c_str(), "r");
  std::string text;
  char buf[512];
  while (p && fgets(buf, sizeof buf, p)) text += buf;
  const int status = p ? pclose(p) : -1;
  if (output) *output = text;
  return WIFEXITED(status) ? WEXITSTATUS(status) : -1;
}

// Finds member `name` in a stored (uncompressed) zip and returns its float payload.
std::vector<float> npz_member(const std::vector<uint8_t>& zip, const std::string& name,
                              std::vector<int64_t>* shape) {
  const std::string file = name + ".npy";
  for (size_t i = 0; i + 30 < zip.size();) {
    uint32_t sig, crc, size;
    uint16_t nlen, xlen;
    std::memcpy(&sig, &zip[i], 4);
    if (sig != 0x04034b50) break;
    std::memcpy(&crc, &zip[i + 14], 4);
    std::memcpy(&size, &zip[i + 18], 4);
    std::memcpy(&nlen, &zip[i + 26], 2);
    std::memcpy(&xlen, &zip[i + 28], 2);
    const std::string member(zip.begin() + i + 30, zip.begin() + i + 30 + nlen);
    const uint8_t* body = &zip[i + 30 + nlen + xlen];
    if (member == file) {
      EXPECT_EQ(crc, uint32_t(::crc32(0L, body, size)));  // zlib's, as numpy's zipfile checks
      const std::string dir = HIDA_TEST_TMP;
      const std::string path = dir + "/" + file;
      FILE* f = std::fopen(path.c_str(), "wb");
      std::fwrite(body, 1, size, f);
      std::fclose(f);
      NpyArray a = read_npy(path);
      *shape = a.shape;
      return a.data;
    }
    i += 30 + nlen + xlen + size;
  }
  ADD_FAILURE() << "no " << file << " in the archive";
  return {};
}

TEST(NnCommand, WritesNpzMatchingTheReference) {
  const std::string dir = HIDA_TEST_TMP;
  std::filesystem::create_directories(dir);
  const SafeTensors io = SafeTensors::read(test::fixture("ddunet_tiny_io.safetensors"));
  PointCloud cloud;
  const auto xyz = test::tensor(io, "xyz"), rgb = test::tensor(io, "rgb");
  for (size_t i = 0; i < xyz.size(); i += 3) {
    cloud.xyz.emplace_back(xyz[i], xyz[i + 1], xyz[i + 2]);
    cloud.rgb.push_back({uint8_t(rgb[i]), uint8_t(rgb[i + 1]), uint8_t(rgb[i + 2])});
  }
  write_ply(dir + "/room.ply", cloud);
  std::string out;
  ASSERT_EQ(run("--weights " + test::fixture("ddunet_tiny.safetensors") + " --cloud " + dir +
                    "/room.ply --out " + dir + "/out.npz --features",
                &out),
            0)
      << out;
  const auto zip = read_binary_file(dir + "/out.npz");
  std::vector<int64_t> shape;
  const auto logits = npz_member(zip, "semantic_logits", &shape);
  EXPECT_EQ(shape, (std::vector<int64_t>{int64_t(cloud.size()), 20}));
  EXPECT_LT(test::relative_error(logits, test::tensor(io, "semantic_logits")), 1e-4);
  const auto offsets = npz_member(zip, "offsets", &shape);
  EXPECT_EQ(shape, (std::vector<int64_t>{int64_t(cloud.size()), 3}));
  EXPECT_LT(test::relative_error(offsets, test::tensor(io, "offsets")), 1e-4);
  npz_member(zip, "features", &shape);
  EXPECT_EQ(shape, (std::vector<int64_t>{int64_t(cloud.size()), 3}));
}

TEST(NnCommand, BadInputGivesAClearErrorAndExitCodeOne) {
  const std::string dir = HIDA_TEST_TMP;
  std::filesystem::create_directories(dir);
  std::string out;
  EXPECT_EQ(run("--weights /nonexistent.safetensors --cloud x.ply --out y.npz", &out), 1);
  EXPECT_NE(out.find("hida net: error:"), std::string::npos) << out;
  write_text_file_atomically(dir + "/trunc.safetensors", "abc");
  EXPECT_EQ(run("--weights " + dir + "/trunc.safetensors --cloud x.ply --out y.npz", &out), 1);
  EXPECT_NE(out.find("too short"), std::string::npos) << out;
  EXPECT_EQ(run("--weights " + test::fixture("ddunet_tiny.safetensors") + " --cloud " + dir +
                    "/missing.ply --out y.npz",
                &out),
            1);
  EXPECT_NE(out.find("missing.ply"), std::string::npos) << out;
  EXPECT_NE(run("--help", &out), 1);
}

}  // namespace
}  // namespace hida::nn
