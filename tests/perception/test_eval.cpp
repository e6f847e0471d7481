// ScanNet evaluation on crafted cases whose answers are worked out by hand from the official
// script's rules (comments show the precision-recall points).
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <fstream>

#include "hida/core/error.hpp"
#include "hida/perception/scannet_eval.hpp"

namespace fs = std::filesystem;
using namespace hida::perception;

namespace {

constexpr int kCabinet = 3, kTable = 7, kChair = 5;

// Vertices [begin, end).
std::vector<uint32_t> range(uint32_t begin, uint32_t end) {
  std::vector<uint32_t> v;
  for (uint32_t i = begin; i < end; ++i) v.push_back(i);
  return v;
}

// 1000 vertices: cabinet instance 1 on [0, 200), table instance 2 on [200, 400), void after.
EvalScene two_objects() {
  EvalScene s;
  s.name = "scene";
  s.gt_ids.assign(1000, 0);
  for (int v = 0; v < 200; ++v) s.gt_ids[v] = kCabinet * 1000 + 1;
  for (int v = 200; v < 400; ++v) s.gt_ids[v] = kTable * 1000 + 2;
  return s;
}

const EvalClass& cls(const EvalResult& r, const std::string& name) {
  for (const auto& c : r.classes)
    if (c.name == name) return c;
  throw std::runtime_error("no class " + name);
}

}  // namespace

TEST(ScanNetEval, PerfectPredictionScoresOneAndEmptyClassesAreNaN) {
  EvalScene s = two_objects();
  s.predictions.push_back({"a", kCabinet, 0.9, range(0, 200)});
  s.predictions.push_back({"b", kTable, 0.7, range(200, 400)});
  const EvalResult r = evaluate_instances({s});
  EXPECT_DOUBLE_EQ(r.ap, 1.0);
  EXPECT_DOUBLE_EQ(r.ap50, 1.0);
  EXPECT_DOUBLE_EQ(r.ap25, 1.0);
  EXPECT_DOUBLE_EQ(cls(r, "cabinet").ap, 1.0);
  EXPECT_TRUE(std::isnan(cls(r, "chair").ap));
  EXPECT_TRUE(std::isnan(cls(r, "bathtub").ap50));
  EXPECT_EQ(r.classes.size(), 18u);
}

TEST(ScanNetEval, LowerScoredFalsePositiveCostsNothingHigherScoredHalvesPrecision) {
  // Table has ground truth but no prediction: AP 0.
  EvalScene s = two_objects();
  s.predictions.push_back({"tp", kCabinet, 0.9, range(0, 200)});
  s.predictions.push_back({"fp", kCabinet, 0.5, range(200, 400)});  // on the table: not void
  EvalResult r = evaluate_instances({s});
  // (score, tp): (0.5, 0), (0.9, 1) -> points p/r (0.5, 1), (1, 1), (1, 0): AP = 0 + .5 + .5.
  EXPECT_DOUBLE_EQ(cls(r, "cabinet").ap50, 1.0);
  EXPECT_DOUBLE_EQ(cls(r, "table").ap50, 0.0);
  EXPECT_DOUBLE_EQ(r.ap50, 0.5);

  s.predictions[1].confidence = 0.95;
  r = evaluate_instances({s});
  // (0.9, 1), (0.95, 0) -> (0.5, 1), (0, 0), (1, 0): AP = 0.5 * 0.5 = 0.25.
  EXPECT_DOUBLE_EQ(cls(r, "cabinet").ap50, 0.25);
  EXPECT_DOUBLE_EQ(cls(r, "cabinet").ap, 0.25);
}

TEST(ScanNetEval, TiedScoresFormOnePoint) {
  EvalScene s = two_objects();
  s.predictions.push_back({"tp", kCabinet, 0.8, range(0, 200)});
  s.predictions.push_back({"fp", kCabinet, 0.8, range(200, 400)});
  const EvalResult r = evaluate_instances({s});
  // One threshold: p = 0.5, r = 1, then (1, 0): AP = 0.5 * 0.5 + 1 * 0.5.
  EXPECT_DOUBLE_EQ(cls(r, "cabinet").ap50, 0.75);
}

TEST(ScanNetEval, OverlapThresholdsAreNumpysArange) {
  // IoU = 150 / 250 = 0.6 exactly, but numpy's "0.60" is 0x1.3333333333334p-1 > 0.6: matched
  // at 0.50, 0.55 and 0.25 only. Elsewhere: a false positive (50 void of 200 = 0.25 <= t) and a
  // hard false negative, AP 0.
  EvalScene s = two_objects();
  std::vector<uint32_t> v = range(50, 200);
  for (uint32_t i = 500; i < 550; ++i) v.push_back(i);
  s.predictions.push_back({"p", kCabinet, 0.9, v});
  const EvalResult r = evaluate_instances({s});
  EXPECT_DOUBLE_EQ(cls(r, "cabinet").ap50, 1.0);
  EXPECT_DOUBLE_EQ(cls(r, "cabinet").ap25, 1.0);
  EXPECT_DOUBLE_EQ(cls(r, "cabinet").ap, 2.0 / 9.0);
}

TEST(ScanNetEval, MostlyVoidPredictionIsIgnoredNotFalse) {
  // 100 vertices: 80 void, 20 on the cabinet (IoU 20/280). Ignored while the void share 0.8 > t
  // (t <= 0.75), a false positive from numpy's "0.80" (0x1.999999999999cp-1 >= 0.8) on.
  // Either way the cabinet is missed: 0.
  // All-void predictions of a class without ground truth leave it NaN.
  EvalScene s = two_objects();
  std::vector<uint32_t> v = range(180, 200);
  for (uint32_t i = 600; i < 680; ++i) v.push_back(i);
  s.predictions.push_back({"p", kCabinet, 0.9, v});
  s.predictions.push_back({"void", kChair, 0.9, range(700, 900)});
  s.predictions.push_back({"tbl", kTable, 0.9, range(200, 400)});
  const EvalResult r = evaluate_instances({s});
  EXPECT_DOUBLE_EQ(cls(r, "cabinet").ap, 0.0);
  EXPECT_DOUBLE_EQ(cls(r, "cabinet").ap25, 0.0);
  EXPECT_TRUE(std::isnan(cls(r, "chair").ap));
  EXPECT_DOUBLE_EQ(r.ap50, 0.5);  // cabinet 0, table 1
}

TEST(ScanNetEval, RegionsBelowOneHundredVerticesDoNotCount) {
  EvalScene s;
  s.name = "small";
  s.gt_ids.assign(500, 0);
  for (int v = 0; v < 99; ++v) s.gt_ids[v] = kChair * 1000 + 1;  // ground truth too small
  for (int v = 100; v < 300; ++v) s.gt_ids[v] = kTable * 1000 + 2;
  s.predictions.push_back({"chair", kChair, 0.9, range(0, 99)});     // exact, but 99 vertices
  s.predictions.push_back({"table", kTable, 0.9, range(100, 199)});  // 99 vertices: skipped
  const EvalResult r = evaluate_instances({s});
  EXPECT_TRUE(std::isnan(cls(r, "chair").ap50));  // no ground truth left
  EXPECT_DOUBLE_EQ(cls(r, "table").ap50, 0.0);    // ground truth, no prediction
  EXPECT_DOUBLE_EQ(r.ap50, 0.0);
}

TEST(ScanNetEval, SecondMatchOfOneInstanceIsAFalsePositiveWithTheLowerScore) {
  // Both IoU 0.9. Predictions go by descending confidence: "sub" (0.9) claims the cabinet, the
  // 0.8 one becomes a false positive with min(0.9, 0.8): (0.8, 0), (0.9, 1) -> AP 1 for
  // t = 0.50 .. 0.85. numpy's "0.90" is above 0.9, so there: two false positives and a missed
  // instance, AP 0. Mean over the nine: 8/9.
  EvalScene s = two_objects();
  s.predictions.push_back({"sub", kCabinet, 0.9, range(0, 180)});
  std::vector<uint32_t> v = range(20, 200);
  s.predictions.push_back({"shift", kCabinet, 0.8, v});
  const EvalResult r = evaluate_instances({s});
  EXPECT_DOUBLE_EQ(cls(r, "cabinet").ap50, 1.0);
  EXPECT_NEAR(cls(r, "cabinet").ap, 8.0 / 9.0, 1e-15);
}

TEST(ScanNetEval, TableMatchesTheScriptsLayout) {
  EvalScene s = two_objects();
  s.predictions.push_back({"a", kCabinet, 0.9, range(0, 200)});
  const std::string t = format_eval_table(evaluate_instances({s}));
  EXPECT_NE(t.find("what           :             AP         AP_50%         AP_25%\n"),
            std::string::npos)
      << t;
  EXPECT_NE(t.find("cabinet        :          1.000          1.000          1.000\n"),
            std::string::npos)
      << t;
  EXPECT_NE(t.find("chair          :            nan            nan            nan\n"),
            std::string::npos)
      << t;
  EXPECT_NE(t.find("average        :          0.500          0.500          0.500\n"),
            std::string::npos)
      << t;
  const std::string j = format_eval_json(evaluate_instances({s}));
  EXPECT_NE(j.find("\"AP50\":0.5"), std::string::npos) << j;
  EXPECT_NE(j.find("\"chair\":{\"AP\":null"), std::string::npos) << j;
}

TEST(ScanNetEval, GroundTruthIdsFromLabels) {
  const auto ids = gt_ids_from_labels({3, 1, 0, 39}, {4, 2, 0, 0});
  EXPECT_EQ(ids, (std::vector<int64_t>{3004, 1002, 0, 0}));
}

namespace {

void write(const fs::path& p, const std::string& text) {
  fs::create_directories(p.parent_path());
  std::ofstream(p) << text;
}

std::string mask_text(size_t n, uint32_t begin, uint32_t end) {
  std::string s;
  for (size_t v = 0; v < n; ++v) s += (v >= begin && v < end) ? "1\n" : "0\n";
  return s;
}

}  // namespace

TEST(ScanNetEval, SubmissionFilesAgreeWithInMemoryAndBadFilesAreNamed) {
  const fs::path dir = fs::path(HIDA_TEST_TMP) / "eval_files";
  fs::remove_all(dir);
  const EvalScene s = two_objects();
  std::string gt;
  for (int64_t id : s.gt_ids) gt += std::to_string(id) + "\n";
  write(dir / "gt" / "scene.txt", gt);
  write(dir / "pred" / "pred_mask" / "scene_0.txt", mask_text(1000, 0, 200));
  write(dir / "pred" / "pred_mask" / "scene_1.txt", mask_text(1000, 200, 400));
  write(dir / "pred" / "scene.txt",
        "pred_mask/scene_0.txt 3 0.900000\npred_mask/scene_1.txt 3 0.950000\n");
  const auto scenes = load_submission((dir / "pred").string(), (dir / "gt").string());
  ASSERT_EQ(scenes.size(), 1u);
  EXPECT_DOUBLE_EQ(cls(evaluate_instances(scenes), "cabinet").ap50, 0.25);

  write(dir / "pred" / "scene.txt", "pred_mask/scene_0.txt 3\n");
  EXPECT_THROW(load_submission((dir / "pred").string(), (dir / "gt").string()), hida::Error);
  write(dir / "pred" / "scene.txt", "../gt/scene.txt 3 0.5\n");
  EXPECT_THROW(load_submission((dir / "pred").string(), (dir / "gt").string()), hida::Error);
  write(dir / "pred" / "pred_mask" / "scene_0.txt", mask_text(999, 0, 200));
  write(dir / "pred" / "scene.txt", "pred_mask/scene_0.txt 3 0.5\n");
  try {
    load_submission((dir / "pred").string(), (dir / "gt").string());
    FAIL() << "a mask with the wrong line count must be refused";
  } catch (const hida::Error& e) {
    EXPECT_NE(std::string(e.what()).find("wrong number of lines"), std::string::npos) << e.what();
  }
  write(dir / "pred" / "other.txt", "");
  EXPECT_THROW(load_submission((dir / "pred").string(), (dir / "gt").string()),
               hida::Error);  // no gt
}
