#!/usr/bin/python3
"""What the simulated training rooms differ in from a real ScanNet room, in numbers.

    /usr/bin/python3 models/domain_gap.py --rooms models/train-data/val-cad \
        --scannet /work/shared/data/scannet_scene0000/scene0000_01

Per room: points, floor area and point density, the share of points labelled wall, floor,
furniture (the 18 instance classes) and ignored (unlabelled clutter, ceiling), objects per
room and per square metre, object size, how high furniture points sit above the floor, the
colour (brightness, saturation, the spread of colour within an object, the contrast between an
object and the wall), and which classes the room holds. The simulated rooms are summarised by
their median and 10-90 % range, the real room by its own value, and each line says how many of
the simulated rooms fall on the real room's side of it. Descriptive only: it chooses nothing, so
run it on validation rooms and the validation scene, never on held-out ones.
"""

from __future__ import annotations

import argparse
import glob
import os
import sys

import numpy as np

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import dataset  # noqa: E402


def hsv_saturation(rgb: np.ndarray) -> np.ndarray:
    c = rgb.astype(np.float32) / 255
    mx, mn = c.max(1), c.min(1)
    return np.where(mx > 0, (mx - mn) / np.maximum(mx, 1e-6), 0)


def room_stats(room) -> dict:
    xyz, rgb, sem, inst = room["xyz"], room["rgb"], room["sem"].astype(int), room["inst"].astype(int)
    n = len(xyz)
    floor_z = np.percentile(xyz[sem == 1, 2], 50) if (sem == 1).any() else np.percentile(xyz[:, 2], 1)
    # Floor area: occupied 10 cm cells of the top view.
    cells = np.unique(np.floor(xyz[:, :2] / 0.1).astype(np.int64), axis=0)
    area = len(cells) * 0.01
    # Density: points per occupied 5 cm voxel.
    vox = np.unique(np.floor(xyz / 0.05).astype(np.int64), axis=0)
    furniture = (sem >= 2) & (sem != dataset.NUM_CLASSES)  # the 18 instance classes
    wall_rgb = rgb[sem == 0].astype(np.float32).mean(0) if (sem == 0).any() else np.zeros(3)
    ids = np.unique(inst[inst >= 0])
    spreads, contrasts, sizes, heights_top = [], [], [], []
    classes = set()
    for i in ids:
        m = inst == i
        if m.sum() < 50:
            continue
        c = rgb[m].astype(np.float32)
        spreads.append(float(c.std(0).mean()))
        contrasts.append(float(np.abs(c.mean(0) - wall_rgb).mean()))
        p = xyz[m]
        sizes.append(float(np.linalg.norm(p.max(0) - p.min(0))))
        heights_top.append(float(p[:, 2].max() - floor_z))
        classes.add(dataset.CLASS_NAMES[int(np.bincount(sem[m][sem[m] >= 0]).argmax())]
                    if (sem[m] >= 0).any() else "?")
    fz = xyz[furniture, 2] - floor_z
    return {
        "points": n,
        "floor area m2": area,
        "points per 5 cm voxel": n / max(len(vox), 1),
        "wall share %": 100 * float((sem == 0).mean()),
        "floor share %": 100 * float((sem == 1).mean()),
        "furniture share %": 100 * float(furniture.mean()),
        "ignored share %": 100 * float((sem < 0).mean()),
        "objects (>= 50 points)": len(spreads),
        "objects per m2": len(spreads) / max(area, 1e-6),
        "object size m (median)": float(np.median(sizes)) if sizes else np.nan,
        "furniture points above 1 m %": 100 * float((fz > 1.0).mean()) if len(fz) else np.nan,
        "brightness (0-255)": float(rgb.astype(np.float32).mean()),
        "saturation (0-1)": float(hsv_saturation(rgb).mean()),
        "colour spread in an object": float(np.median(spreads)) if spreads else np.nan,
        "object-wall contrast": float(np.median(contrasts)) if contrasts else np.nan,
        "classes": classes,
    }


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--rooms", required=True, help="a folder of simulated rooms (roomNNNNN/)")
    ap.add_argument("--scannet", required=True, help="a ScanNet scene folder of the shared data")
    ap.add_argument("--max-rooms", type=int, default=60)
    a = ap.parse_args()
    dirs = sorted(glob.glob(os.path.join(a.rooms, "room*")))[: a.max_rooms]
    sim = [room_stats(dataset.load_room(d)) for d in dirs]
    real = room_stats(dataset.load_scannet(a.scannet))
    print(f"{len(sim)} simulated rooms ({a.rooms}) against {os.path.basename(a.scannet.rstrip('/'))}\n")
    print(f"{'':34s} {'sim median':>11s} {'sim 10-90 %':>17s} {'real':>9s}  sim rooms beyond real")
    for k, v in real.items():
        if k == "classes":
            continue
        vals = np.array([s[k] for s in sim], float)
        lo, med, hi = np.nanpercentile(vals, [10, 50, 90])
        side = (vals >= v).mean() if v >= med else (vals <= v).mean()
        print(f"{k:34s} {med:11.2f} {lo:8.2f}-{hi:<8.2f} {v:9.2f}  {100 * side:5.0f} %")
    counts = {}
    for s in sim:
        for c in s["classes"]:
            counts[c] = counts.get(c, 0) + 1
    print("\nclasses of the real room's objects, and the share of simulated rooms holding each:")
    for c in sorted(real["classes"]):
        print(f"  {c:16s} {100 * counts.get(c, 0) / len(sim):5.0f} %")


if __name__ == "__main__":
    main()
