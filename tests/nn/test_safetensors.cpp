// The weight loader: good files load; each kind of damage is refused with a message that names
// what is wrong (header length, JSON, offsets, dtype, shape, missing or extra tensors).
#include <algorithm>
#include <fstream>
#include <nlohmann/json.hpp>

#include "fixture.hpp"
#include "hida/core/error.hpp"
#include "hida/core/files.hpp"
#include "hida/nn/nn.hpp"

namespace hida::nn {
namespace {

std::vector<uint8_t> file_bytes(const std::string& header, size_t data_bytes) {
  // Sized once and filled in place (growing an 8-byte vector trips a GCC 12 -Warray-bounds
  // false positive inside std::vector::insert).
  std::vector<uint8_t> b(8 + header.size() + data_bytes, 0);
  const uint64_t n = header.size();
  for (int i = 0; i < 8; ++i) b[i] = static_cast<uint8_t>(n >> (8 * i));
  std::copy(header.begin(), header.end(), b.begin() + 8);
  return b;
}

std::string error_of(std::vector<uint8_t> bytes) {
  try {
    SafeTensors::parse(std::move(bytes), "w.safetensors");
  } catch (const hida::Error& e) { return e.what(); }
  return "";
}

TEST(NnSafetensors, ParsesTensorsAndMetadata) {
  const auto st = SafeTensors::parse(
      file_bytes(
          R"({"__metadata__":{"m":"16"},"a":{"dtype":"F32","shape":[2,3],"data_offsets":[0,24]}})",
          24),
      "ok");
  EXPECT_EQ(st.meta("m"), "16");
  EXPECT_EQ(st.f32("a", {2, 3}).size(), 6u);
  EXPECT_THROW(st.f32("a", {3, 2}), hida::Error);
  EXPECT_THROW(st.meta("levels"), hida::Error);
  EXPECT_THROW(st.info("b"), hida::Error);
}

TEST(NnSafetensors, RefusesDamagedFilesNamingTheFault) {
  const std::string ok = R"({"a":{"dtype":"F32","shape":[2],"data_offsets":[0,8]}})";
  EXPECT_NE(error_of({1, 2, 3}).find("too short"), std::string::npos);
  auto big = file_bytes(ok, 8);
  big[3] = 0x7f;  // header length far beyond the file
  EXPECT_NE(error_of(big).find("header length"), std::string::npos);
  EXPECT_NE(error_of(file_bytes("{\"a\":", 0)).find("not valid JSON"), std::string::npos);
  EXPECT_NE(error_of(file_bytes(ok, 4)).find("'a' offsets [0, 8] lie outside"), std::string::npos);
  EXPECT_NE(error_of(file_bytes(R"({"a":{"dtype":"F32","shape":[3],"data_offsets":[0,8]}})", 8))
                .find("'a' is F32 [3] (12 bytes)"),
            std::string::npos);
  EXPECT_NE(error_of(file_bytes(R"({"a":{"dtype":"Q7","shape":[2],"data_offsets":[0,8]}})", 8))
                .find("unknown dtype 'Q7'"),
            std::string::npos);
  EXPECT_NE(error_of(file_bytes(R"({"a":{"dtype":"F32","shape":[-2],"data_offsets":[0,8]}})", 8))
                .find("'a'"),
            std::string::npos);
  EXPECT_NE(error_of(file_bytes(R"({"a":{"dtype":"F32","shape":[2],"data_offsets":[0,8]},)"
                                R"("b":{"dtype":"F32","shape":[2],"data_offsets":[4,12]}})",
                                12))
                .find("overlap"),
            std::string::npos);
  EXPECT_NE(error_of(file_bytes(R"({"a":{"dtype":"F32","shape":[2]}})", 8)).find("data_offsets"),
            std::string::npos);
}

// Rewrites a fixture's header (keeping the data) to damage one entry.
std::string damaged_copy(const std::string& name,
                         const std::function<void(nlohmann::json&)>& edit) {
  std::vector<uint8_t> b = read_binary_file(test::fixture("ddunet_tiny.safetensors"));
  uint64_t n = 0;
  for (int i = 7; i >= 0; --i) n = (n << 8) | b[i];
  nlohmann::json h = nlohmann::json::parse(b.begin() + 8, b.begin() + 8 + static_cast<long>(n));
  edit(h);
  std::string text = h.dump();
  std::vector<uint8_t> out(8);
  for (int i = 0; i < 8; ++i) out[i] = static_cast<uint8_t>(uint64_t(text.size()) >> (8 * i));
  out.insert(out.end(), text.begin(), text.end());
  out.insert(out.end(), b.begin() + 8 + static_cast<long>(n), b.end());
  const std::string dir = HIDA_TEST_TMP;
  std::filesystem::create_directories(dir);
  const std::string path = dir + "/" + name;
  std::ofstream(path, std::ios::binary)
      .write(reinterpret_cast<const char*>(out.data()), out.size());
  return path;
}

std::string load_error(const std::string& path) {
  try {
    Model::load(path, 1);
  } catch (const hida::Error& e) { return e.what(); }
  return "";
}

TEST(NnSafetensors, ModelLoaderChecksNamesShapesAndMetadata) {
  EXPECT_EQ(load_error(test::fixture("ddunet_tiny.safetensors")), "");
  EXPECT_NE(load_error(damaged_copy("missing.safetensors", [](auto& h) { h.erase("linear.bias"); }))
                .find("missing tensor 'linear.bias'"),
            std::string::npos);
  EXPECT_NE(load_error(damaged_copy("extra.safetensors",
                                    [](auto& h) { h["stray.weight"] = h["linear.bias"]; }))
                .find("stray.weight"),
            std::string::npos);
  EXPECT_NE(
      load_error(damaged_copy(
                     "shape.safetensors",
                     [](auto& h) {
                       h["unet.conv.2.weight"]["shape"] = {2, 2, 2, 6, 3};  // same bytes, RSKC-like
                     }))
          .find("'unet.conv.2.weight' has shape [2,2,2,6,3], expected [2,2,2,3,6]"),
      std::string::npos);
  EXPECT_NE(load_error(damaged_copy("dtype.safetensors",
                                    [](auto& h) { h["linear.bias"]["dtype"] = "I32"; }))
                .find("'linear.bias' is I32, expected F32"),
            std::string::npos);
  EXPECT_NE(load_error(damaged_copy("arch.safetensors",
                                    [](auto& h) { h["__metadata__"]["architecture"] = "resnet"; }))
                .find("architecture 'resnet'"),
            std::string::npos);
  EXPECT_NE(load_error(damaged_copy("levels.safetensors",
                                    [](auto& h) { h["__metadata__"]["levels"] = "4"; }))
                .find("not part of the network"),
            std::string::npos);
  EXPECT_NE(load_error(damaged_copy("layout.safetensors",
                                    [](auto& h) { h["__metadata__"]["weight_layout"] = "RSKC"; }))
                .find("weight_layout 'RSKC'"),
            std::string::npos);
  EXPECT_NE(load_error("/nonexistent/w.safetensors").find("/nonexistent/w.safetensors"),
            std::string::npos);
}

// The clustering radius travels with the weights: it was tuned for their voxel size.
TEST(NnSafetensors, ClusterRadiusComesFromTheMetadata) {
  EXPECT_FLOAT_EQ(Model::load(test::fixture("ddunet_tiny.safetensors"), 1).cluster_radius_m(),
                  0.03f);  // absent: 1.5 voxels at scale 50
  const std::string tuned = damaged_copy(
      "radius.safetensors", [](auto& h) { h["__metadata__"]["cluster_radius"] = "0.08"; });
  EXPECT_FLOAT_EQ(Model::load(tuned, 1).cluster_radius_m(), 0.08f);
  EXPECT_NE(load_error(damaged_copy("radius_bad.safetensors",
                                    [](auto& h) { h["__metadata__"]["cluster_radius"] = "-0.1"; }))
                .find("'cluster_radius' = '-0.1' is not a positive number"),
            std::string::npos);
}

// Guidance's per-class score thresholds travel with the weights too: they were chosen on the
// scores these weights give. A file without them says so by empty lists; a malformed list is an
// error naming the key.
TEST(NnSafetensors, ScoreThresholdsComeFromTheMetadata) {
  const Model plain = Model::load(test::fixture("ddunet_tiny.safetensors"), 1);
  EXPECT_TRUE(plain.certain_thresholds().empty());
  EXPECT_TRUE(plain.maybe_thresholds().empty());
  const int classes = 20;
  auto list = [&](double first) {
    std::string s = "[" + std::to_string(first);
    for (int c = 1; c < classes; ++c) s += ", 0.5";
    return s + "]";
  };
  const std::string calibrated = damaged_copy("thresholds.safetensors", [&](auto& h) {
    h["__metadata__"]["certain_thresholds"] = list(1.01);
    h["__metadata__"]["maybe_thresholds"] = list(0.25);
  });
  ASSERT_EQ(load_error(calibrated), "");
  const Model m = Model::load(calibrated, 1);
  ASSERT_EQ(m.certain_thresholds().size(), size_t(classes));
  EXPECT_FLOAT_EQ(m.certain_thresholds()[0], 1.01f);  // above 1: never certain
  EXPECT_FLOAT_EQ(m.maybe_thresholds()[0], 0.25f);
  EXPECT_FLOAT_EQ(m.maybe_thresholds()[19], 0.5f);
  EXPECT_NE(load_error(damaged_copy(
                           "thresholds_short.safetensors",
                           [](auto& h) { h["__metadata__"]["certain_thresholds"] = "[0.5, 0.5]"; }))
                .find("'certain_thresholds' is not a JSON list of"),
            std::string::npos);
  EXPECT_NE(load_error(damaged_copy("thresholds_text.safetensors",
                                    [&](auto& h) {
                                      h["__metadata__"]["maybe_thresholds"] =
                                          "[\"high\"" + list(0.5).substr(4);
                                    }))
                .find("'maybe_thresholds'"),
            std::string::npos);
}

}  // namespace
}  // namespace hida::nn
