// ScanNet v2's 20 benchmark classes, their NYU40 ids, and name lookups. Class index c in
// [0, 20) is what the network predicts; NYU40 ids are what labelled clouds carry.
#pragma once

#include <array>
#include <cstdint>
#include <optional>
#include <string_view>

namespace hida {

inline constexpr int kNumClasses = 20;

struct ClassInfo {
  std::string_view name;  // ScanNet benchmark spelling, e.g. "shower curtain"
  int32_t nyu40_id;
};

// Order of the benchmark (and of PointGroup's semantic head): wall, floor, cabinet, ...
inline constexpr std::array<ClassInfo, kNumClasses> kClasses{{
    {"wall", 1},    {"floor", 2},      {"cabinet", 3},       {"bed", 4},
    {"chair", 5},   {"sofa", 6},       {"table", 7},         {"door", 8},
    {"window", 9},  {"bookshelf", 10}, {"picture", 11},      {"counter", 12},
    {"desk", 14},   {"curtain", 16},   {"refrigerator", 24}, {"shower curtain", 28},
    {"toilet", 33}, {"sink", 34},      {"bathtub", 36},      {"otherfurniture", 39},
}};

// ScanNet's colours for its 20 classes (the benchmark's palette, in kClasses order), for clouds
// coloured by class; points of no benchmark class get kUnlabelledColour.
inline constexpr std::array<std::array<uint8_t, 3>, kNumClasses> kClassColours{{
    {174, 199, 232}, {152, 223, 138}, {31, 119, 180},  {255, 187, 120}, {188, 189, 34},
    {140, 86, 75},   {255, 152, 150}, {214, 39, 40},   {197, 176, 213}, {148, 103, 189},
    {196, 156, 148}, {23, 190, 207},  {247, 182, 210}, {219, 219, 141}, {255, 127, 14},
    {158, 218, 229}, {44, 160, 44},   {112, 128, 144}, {227, 119, 194}, {82, 84, 163},
}};
inline constexpr std::array<uint8_t, 3> kUnlabelledColour{128, 128, 128};

// Wall and floor are "stuff": excluded from instance clustering and instance evaluation.
inline constexpr bool is_instance_class(int class_index) { return class_index >= 2; }

// NYU40 id -> class index, or -1 for ids outside the 20 benchmark classes.
int class_from_nyu40(int32_t nyu40_id);
// Benchmark name ("chair", "shower curtain" or "shower_curtain") -> class index.
std::optional<int> class_from_name(std::string_view name);

}  // namespace hida
