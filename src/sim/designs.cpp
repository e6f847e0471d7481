#include "sim/designs.hpp"

#include <algorithm>
#include <cmath>
#include <numbers>

namespace hida::sim::design {

// Styles: 0 four legs, 1 office chair, 2 armchair (not for tables and desks).
Design chair(Rng& rng, bool armchair_ok) {
  Design d{"chair", 5, {}};
  const int style = rng.integer(0, armchair_ok ? 2 : 1);
  const double w = rng.uniform(0.42, 0.5), depth = rng.uniform(0.42, 0.5),
               seat = rng.uniform(0.43, 0.48);
  if (style == 0) {  // four legs, wooden or metal
    const Material frame = rng.chance(0.5) ? wood(rng) : (rng.chance(0.5) ? kChrome : kBlack);
    const Material seat_m = rng.chance(0.5) ? frame : fabric(rng);
    const double t = 0.04, leg = rng.uniform(0.015, 0.022);
    d.parts.push_back(box(0, 0, seat - t, depth, w, t, seat_m));
    for (int sx : {-1, 1})
      for (int sy : {-1, 1})
        d.parts.push_back(
            cylinder(sx * (depth / 2 - 0.03), sy * (w / 2 - 0.03), 0, leg, seat - t, frame));
    d.parts.push_back(box(-depth / 2 + 0.02, 0, seat, 0.04, w, rng.uniform(0.35, 0.48), seat_m));
  } else if (style == 1) {  // office chair: star base, column, seat, back
    const Material m = rng.chance(0.6) ? kBlack : fabric(rng);
    d.parts.push_back(cylinder(0, 0, 0, 0.3, 0.06, kBlack));
    d.parts.push_back(cylinder(0, 0, 0.06, 0.03, seat - 0.14, kSteel));
    d.parts.push_back(box(0, 0, seat - 0.08, depth, w, 0.08, m));
    d.parts.push_back(
        box(-depth / 2 + 0.03, 0, seat + 0.08, 0.06, w * 0.95, rng.uniform(0.4, 0.55), m));
    d.parts.push_back(box(-depth / 2 + 0.03, 0, seat, 0.04, 0.06, 0.08, kBlack));
  } else {  // armchair
    const Material m = fabric(rng);
    const double aw = w + 0.3, ad = depth + 0.25;
    d.parts.push_back(box(0, 0, 0.1, ad, aw, seat - 0.1, m));
    d.parts.push_back(box(-ad / 2 + 0.1, 0, seat, 0.2, aw, rng.uniform(0.35, 0.45), m));
    for (int s : {-1, 1})
      d.parts.push_back(box(0.02, s * (aw / 2 - 0.08), seat, ad - 0.04, 0.16, 0.18, m));
    for (int sx : {-1, 1})
      for (int sy : {-1, 1})
        d.parts.push_back(
            box(sx * (ad / 2 - 0.05), sy * (aw / 2 - 0.05), 0, 0.05, 0.05, 0.1, kBlack));
  }
  return d;
}

Design table(Rng& rng, double length, double width, double height) {
  Design d{"table", 7, {}};
  const Material top = wood(rng), leg_m = rng.chance(0.6) ? top : kSteel;
  const double t = rng.uniform(0.03, 0.05), leg = rng.uniform(0.045, 0.07);
  d.parts.push_back(box(0, 0, height - t, length, width, t, top));
  for (int sx : {-1, 1})
    for (int sy : {-1, 1})
      d.parts.push_back(box(sx * (length / 2 - 0.04 - leg / 2), sy * (width / 2 - 0.04 - leg / 2),
                            0, leg, leg, height - t, leg_m));
  return d;
}

Design round_table(Rng& rng, double radius) {
  Design d{"table", 7, {}};
  const Material top = wood(rng);
  d.parts.push_back(cylinder(0, 0, 0.72, radius, 0.03, top));
  d.parts.push_back(cylinder(0, 0, 0.02, 0.05, 0.7, top));
  d.parts.push_back(cylinder(0, 0, 0, 0.25, 0.02, kBlack));
  return d;
}

Design desk(Rng& rng, DeskSize& size) {
  Design d{"desk", 14, {}};
  const Material m = wood(rng);
  const double w = rng.uniform(1.0, 1.6), depth = rng.uniform(0.6, 0.8),
               h = rng.uniform(0.72, 0.76);
  d.parts.push_back(box(0, 0, h - 0.03, depth, w, 0.03, m));
  d.parts.push_back(box(0, -w / 2 + 0.01, 0, depth, 0.02, h - 0.03, m));  // side panel
  const double ped = rng.uniform(0.35, 0.45);                             // drawer pedestal
  size = {depth, (0.02 - ped) / 2, w - ped - 0.02};
  d.parts.push_back(box(0, w / 2 - ped / 2, 0, depth, ped, h - 0.03, m));
  for (int i = 0; i < 3; ++i)
    d.parts.push_back(
        box(depth / 2 + 0.01, w / 2 - ped / 2, 0.12 + i * 0.2, 0.02, 0.12, 0.02, kSteel));
  d.parts.push_back(box(-depth / 2 + 0.01, 0, h - 0.4, 0.02, w - ped, 0.35, m));  // modesty panel
  return d;
}

Design bed(Rng& rng, double& width_out) {
  Design d{"bed", 4, {}};
  const Material frame = wood(rng), sheet = rng.chance(0.5) ? kWhite : fabric(rng);
  const double w = rng.chance(0.5) ? rng.uniform(0.9, 1.0) : rng.uniform(1.4, 1.8),
               len = rng.uniform(1.95, 2.15);
  width_out = w;
  const double base = rng.uniform(0.25, 0.35), mattress = rng.uniform(0.18, 0.25);
  d.parts.push_back(box(0.03, 0, 0.05, len - 0.06, w, base - 0.05, frame));
  for (int sx : {-1, 1})
    for (int sy : {-1, 1})
      d.parts.push_back(
          box(0.03 + sx * (len / 2 - 0.08), sy * (w / 2 - 0.05), 0, 0.06, 0.06, 0.05, frame));
  d.parts.push_back(box(0.04, 0, base, len - 0.1, w - 0.04, mattress, sheet));
  d.parts.push_back(
      box(-len / 2 + 0.03, 0, 0, 0.06, w + 0.04, rng.uniform(0.9, 1.15), frame));  // headboard
  const int pillows = w > 1.2 ? 2 : 1;
  for (int i = 0; i < pillows; ++i) {
    const double y = pillows == 1 ? 0 : (i ? 1 : -1) * w / 4;
    d.parts.push_back(box(-len / 2 + 0.3, y, base + mattress, 0.35,
                          std::min(0.6, w / pillows - 0.1), 0.12, kWhite));
  }
  return d;
}

Design sofa(Rng& rng, double& depth_out) {
  Design d{"sofa", 6, {}};
  const Material m = fabric(rng);
  const double w = rng.uniform(1.6, 2.4), depth = rng.uniform(0.8, 0.95),
               seat = rng.uniform(0.4, 0.45);
  depth_out = depth;
  const double arm = rng.uniform(0.14, 0.22), back = rng.uniform(0.75, 0.9);
  d.parts.push_back(box(0.05, 0, 0.1, depth - 0.1, w - 2 * arm, seat - 0.1, m));  // seat
  d.parts.push_back(box(-depth / 2 + 0.1, 0, 0.1, 0.2, w, back - 0.1, m));        // back
  for (int s : {-1, 1}) d.parts.push_back(box(0, s * (w / 2 - arm / 2), 0.1, depth, arm, 0.5, m));
  for (int sx : {-1, 1})
    for (int sy : {-1, 1})
      d.parts.push_back(
          cylinder(sx * (depth / 2 - 0.06), sy * (w / 2 - 0.06), 0, 0.025, 0.1, kBlack));
  const int cushions = w > 2.0 ? 3 : 2;
  const double cw = (w - 2 * arm) / cushions;
  for (int i = 0; i < cushions; ++i)
    d.parts.push_back(
        box(-depth / 2 + 0.28, -w / 2 + arm + cw * (i + 0.5), seat, 0.16, cw - 0.04, 0.35, m));
  return d;
}

Design bookshelf(Rng& rng, double max_height) {
  Design d{"bookshelf", 10, {}};
  const Material m = wood(rng);
  const double w = rng.uniform(0.6, 1.2), depth = rng.uniform(0.28, 0.38),
               h = std::min(max_height, rng.uniform(1.2, 2.0)), t = 0.02;
  for (int s : {-1, 1}) d.parts.push_back(box(0, s * (w / 2 - t / 2), 0, depth, t, h, m));
  d.parts.push_back(box(-depth / 2 + 0.005, 0, 0, 0.01, w - 2 * t, h, m));  // back
  const int shelves = std::max(3, int(h / 0.35));
  const double pitch = (h - t) / shelves;
  for (int i = 0; i <= shelves; ++i)
    d.parts.push_back(box(0, 0, i * pitch, depth, w - 2 * t, t, m));
  for (int i = 0; i < shelves; ++i) {  // rows of books, some shelves part-filled
    double y = -w / 2 + t;
    const double end = w / 2 - t - rng.uniform(0.0, w * 0.5);
    while (y < end - 0.1) {
      const double run = std::min(end - y, rng.uniform(0.1, 0.35));
      const double bh = std::min(pitch - t - 0.02, rng.uniform(0.16, 0.3));
      d.parts.push_back(box(0.01, y + run / 2, i * pitch + t, depth - 0.06, run, bh, fabric(rng)));
      y += run + rng.uniform(0.0, 0.08);
    }
  }
  return d;
}

Design cabinet(Rng& rng, double w, double depth, double h) {
  Design d{"cabinet", 3, {}};
  const Material m = rng.chance(0.5) ? wood(rng) : kWhite;
  d.parts.push_back(box(0.01, 0, 0, depth - 0.04, w - 0.04, 0.08, kBlack));  // plinth
  d.parts.push_back(box(0, 0, 0.08, depth, w, h - 0.08, m));
  const int doors = w > 0.7 ? 2 : 1;
  for (int i = 0; i < doors; ++i) {
    const double y = doors == 1 ? w / 2 - 0.08 : (i ? 0.05 : -0.05);
    d.parts.push_back(box(depth / 2 + 0.01, y, std::min(h - 0.2, 0.9), 0.02, 0.02, 0.12, kSteel));
  }
  return d;
}

Design otherfurniture(Rng& rng) {
  Design d{"otherfurniture", 39, {}};
  switch (rng.integer(0, 3)) {
    case 0: {  // cardboard box(es)
      const double s = rng.uniform(0.3, 0.6);
      d.parts.push_back(
          box(0, 0, 0, s, s * rng.uniform(0.7, 1.2), s * rng.uniform(0.6, 1.0), kCardboard));
      if (rng.chance(0.4))
        d.parts.push_back(
            box(0, 0, d.parts[0].half.z() * 2, s * 0.7, s * 0.7, s * 0.5, kCardboard));
      break;
    }
    case 1:
      d.parts.push_back(
          cylinder(0, 0, 0, rng.uniform(0.15, 0.2), rng.uniform(0.35, 0.5), fabric(rng)));
      break;   // stool / basket
    case 2: {  // ottoman
      d.parts.push_back(box(0, 0, 0, rng.uniform(0.45, 0.7), rng.uniform(0.45, 0.7),
                            rng.uniform(0.38, 0.45), fabric(rng)));
      break;
    }
    default:
      d.parts.push_back(cylinder(0, 0, 0, rng.uniform(0.12, 0.18), rng.uniform(0.3, 0.45), kSteel));
      break;  // bin
  }
  return d;
}

Design nightstand(Rng& rng) {
  Design d{"otherfurniture", 39, {}};
  d.catalogue_nyu40 = 32;  // ScanNet labels night stands 32, outside the benchmark
  const Material m = wood(rng);
  const double s = rng.uniform(0.38, 0.5), h = rng.uniform(0.45, 0.6);
  d.parts.push_back(box(0, 0, 0, s, s, h, m));
  d.parts.push_back(box(s / 2 + 0.01, 0, h - 0.12, 0.02, 0.12, 0.02, kSteel));
  return d;
}

Design refrigerator(Rng& rng) {
  Design d{"refrigerator", 24, {}};
  const Material m = rng.chance(0.5) ? kWhite : kChrome;
  const double w = rng.uniform(0.6, 0.75), depth = rng.uniform(0.65, 0.75),
               h = rng.uniform(1.7, 1.9);
  d.parts.push_back(box(0, 0, 0, depth, w, h, m));
  d.parts.push_back(box(depth / 2 + 0.015, -w / 2 + 0.06, h * 0.4, 0.03, 0.03, 0.5, kSteel));
  d.parts.push_back(box(depth / 2 + 0.015, -w / 2 + 0.06, h * 0.72, 0.03, 0.03, 0.25, kSteel));
  return d;
}

Design toilet(Rng& rng) {
  Design d{"toilet", 33, {}};
  const double r = rng.uniform(0.18, 0.2);
  d.parts.push_back(box(-0.3, 0, 0.4, 0.18, rng.uniform(0.38, 0.45), 0.38, kCeramic));  // tank
  d.parts.push_back(cylinder(-0.02, 0, 0, 0.13, 0.3, kCeramic));                        // foot
  d.parts.push_back(cylinder(0.0, 0, 0.3, r, 0.1, kCeramic));                           // bowl rim
  d.parts.push_back(cylinder(0.0, 0, 0.4, r, 0.02, kWhite));                            // seat
  d.parts.push_back(box(-0.15, 0, 0.3, 0.14, 0.24, 0.1, kCeramic));
  return d;
}

Design pedestal_sink(Rng& rng) {
  Design d{"sink", 34, {}};
  const double w = rng.uniform(0.5, 0.6), depth = rng.uniform(0.4, 0.48),
               top = rng.uniform(0.82, 0.88);
  d.parts.push_back(cylinder(-depth / 2 + 0.15, 0, 0, 0.09, top - 0.17, kCeramic));
  d.parts.push_back(box(0, 0, top - 0.17, depth, w, 0.17, kCeramic));
  d.parts.push_back(cylinder(-depth / 2 + 0.05, 0, top, 0.02, 0.15, kChrome));  // tap
  return d;
}

Design kitchen_sink(Rng& rng, double counter_top) {
  Design d{"sink", 34, {}};
  d.catalogue_nyu40 = 0;
  const double w = rng.uniform(0.5, 0.7);
  d.parts.push_back(box(0.02, 0, counter_top, 0.45, w, 0.03, kChrome));
  d.parts.push_back(cylinder(-0.2, 0, counter_top, 0.02, 0.3, kChrome));
  d.parts.push_back(box(-0.12, 0, counter_top + 0.26, 0.16, 0.03, 0.03, kChrome));
  return d;
}

Design bathtub(Rng& rng, double& length_out, double& depth_out) {
  Design d{"bathtub", 36, {}};
  const double len = rng.uniform(1.5, 1.8), depth = rng.uniform(0.7, 0.8),
               h = rng.uniform(0.5, 0.6), t = 0.08;
  length_out = len, depth_out = depth;
  d.parts.push_back(box(0, 0, 0, depth, len, 0.12, kCeramic));  // bottom
  for (int s : {-1, 1}) {
    d.parts.push_back(box(s * (depth / 2 - t / 2), 0, 0.12, t, len, h - 0.12, kCeramic));
    d.parts.push_back(box(0, s * (len / 2 - t / 2), 0.12, depth - 2 * t, t, h - 0.12, kCeramic));
  }
  return d;
}

Design shower_curtain(Rng& rng, double length) {
  Design d{"shower curtain", 28, {}};
  d.catalogue_nyu40 = 0;
  const Material m = rng.chance(0.5) ? kWhite : fabric(rng);
  const double covered = length * rng.uniform(0.35, 0.8);
  d.parts.push_back(box(0, -length / 2 + covered / 2, 0.65, 0.02, covered, 1.35, m));
  d.parts.push_back(box(0, 0, 2.0, 0.02, length, 0.02, kChrome));  // rod
  return d;
}

Design curtain(double width, double height, const Material& m) {
  Design d{"curtain", 16, {}};
  d.catalogue_nyu40 = 0;
  // Folds: alternating slabs give the wavy surface a real curtain has.
  const int folds = std::max(2, int(width / 0.1));
  for (int i = 0; i < folds; ++i)
    d.parts.push_back(box((i % 2) * 0.04, -width / 2 + width * (i + 0.5) / folds, 0.02, 0.04,
                          width / folds + 0.01, height - 0.02, m));
  return d;
}

Design picture(Rng& rng) {
  Design d{"picture", 11, {}};
  d.catalogue_nyu40 = 0;
  const double w = rng.uniform(0.3, 1.0), h = rng.uniform(0.3, 0.8);
  d.parts.push_back(box(0, 0, 0, 0.025, w, h, wood(rng)));
  d.parts.push_back(box(0.0125, 0, 0.04, 0.005, w - 0.08, h - 0.08, fabric(rng)));
  return d;
}

Design counter_top(Rng& rng, double length, double depth, double height) {
  Design d{"counter", 12, {}};
  d.catalogue_nyu40 = 0;
  d.parts.push_back(box(0.02, 0, height - 0.04, depth + 0.04, length, 0.04,
                        rng.chance(0.5) ? kSteel : wood(rng)));
  return d;
}

Design door_leaf(Rng& rng, double width, double height) {
  Design d{"door", 8, {}};
  d.catalogue_nyu40 = 0;
  const Material m = rng.chance(0.6) ? kWhite : wood(rng);
  d.parts.push_back(box(0, 0, 0, 0.04, width, height, m));
  d.parts.push_back(box(0.03, width / 2 - 0.08, 1.0, 0.02, 0.12, 0.02, kChrome));  // handle
  return d;
}

Design keep_clear(double sx, double sy, double z0, double sz, double cx) {
  Design d{"", 0, {box(cx, 0, z0, sx, sy, sz, {})}, false};
  return d;
}

}  // namespace hida::sim::design
