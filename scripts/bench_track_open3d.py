#!/usr/bin/python3
"""Open3D's RGB-D odometry (the peer of `hida bench track`) on a TUM / sim / Redwood folder.

Frame-to-frame odometry (Steinbruecker et al. 2011 / Park et al. 2017 hybrid term), the same
frames the hida tracker reads: TUM layout (depth.txt + rgb.txt, pairs within 20 ms) or Redwood
layout (rgbd.match, or depth/ + color|image|rgb/, 30 Hz). Writes a TUM trajectory stamped like
hida's source and prints one JSON line: frames, failed pairs, seconds per pair.

  /usr/bin/python3 scripts/bench_track_open3d.py FOLDER --fx .. --fy .. --cx .. --cy ..
      --depth-scale 5000 --frames N --out traj.txt
Run it with OMP_NUM_THREADS=1 for a one-core comparison.
"""
import argparse
import json
import os
import sys
import time

import numpy as np
import open3d as o3d


def read_list(path):
    out = []
    with open(path) as f:
        for line in f:
            line = line.replace(",", " ").replace("\t", " ").strip()
            if not line or line.startswith("#"):
                continue
            t, p = line.split()[:2]
            out.append((float(t), p))
    return sorted(out)


def frames_of(folder):
    """(timestamp, depth path, colour path) per frame, as hida's TUM source pairs them."""
    if os.path.exists(os.path.join(folder, "depth.txt")):
        depth = read_list(os.path.join(folder, "depth.txt"))
        rgb = read_list(os.path.join(folder, "rgb.txt"))
        used, out = set(), []
        for t, d in depth:  # nearest colour within 20 ms, each used once
            best = min((abs(t - tc), i) for i, (tc, _) in enumerate(rgb) if i not in used)
            if best[0] >= 0.02:
                raise SystemExit(f"{folder}: no colour image within 20 ms of depth {t}")
            used.add(best[1])
            out.append((t, os.path.join(folder, d), os.path.join(folder, rgb[best[1]][1])))
        return out
    if os.path.exists(os.path.join(folder, "rgbd.match")):
        pairs = [l.split() for l in open(os.path.join(folder, "rgbd.match")) if l.strip()]
    else:
        depth = sorted(os.listdir(os.path.join(folder, "depth")))
        sub = next(s for s in ("color", "image", "rgb") if os.path.isdir(os.path.join(folder, s)))
        colour = sorted(os.listdir(os.path.join(folder, sub)))
        pairs = [(os.path.join("depth", d), os.path.join(sub, c)) for d, c in zip(depth, colour)]
    return [(k / 30.0, os.path.join(folder, d), os.path.join(folder, c)) for k, (d, c) in enumerate(pairs)]


def tum_line(t, T):
    q = quaternion(T[:3, :3])
    x, y, z = T[:3, 3]
    return f"{t:.6f} {x:.6f} {y:.6f} {z:.6f} {q[0]:.9f} {q[1]:.9f} {q[2]:.9f} {q[3]:.9f}"


def quaternion(R):
    """(x, y, z, w) of a rotation matrix (Shepperd's method)."""
    tr = np.trace(R)
    if tr > 0:
        s = 2 * np.sqrt(tr + 1)
        return ((R[2, 1] - R[1, 2]) / s, (R[0, 2] - R[2, 0]) / s, (R[1, 0] - R[0, 1]) / s, s / 4)
    i = int(np.argmax(np.diag(R)))
    j, k = (i + 1) % 3, (i + 2) % 3
    s = 2 * np.sqrt(1 + R[i, i] - R[j, j] - R[k, k])
    q = [0.0, 0.0, 0.0, 0.0]
    q[i] = s / 4
    q[j] = (R[j, i] + R[i, j]) / s
    q[k] = (R[k, i] + R[i, k]) / s
    q[3] = (R[k, j] - R[j, k]) / s
    return tuple(q)


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("folder")
    for k in ("fx", "fy", "cx", "cy"):
        ap.add_argument("--" + k, type=float, required=True)
    ap.add_argument("--depth-scale", type=float, required=True, help="depth counts per metre")
    ap.add_argument("--max-depth", type=float, default=6.0)
    ap.add_argument("--frames", type=int, default=-1)
    ap.add_argument("--out", required=True)
    a = ap.parse_args()

    frames = frames_of(a.folder)
    if a.frames > 0:
        frames = frames[: a.frames]
    first = o3d.io.read_image(frames[0][1])
    h, w = np.asarray(first).shape[:2]
    intrinsic = o3d.camera.PinholeCameraIntrinsic(w, h, a.fx, a.fy, a.cx, a.cy)
    option = o3d.pipelines.odometry.OdometryOption()
    option.depth_max = a.max_depth
    jacobian = o3d.pipelines.odometry.RGBDOdometryJacobianFromHybridTerm()

    def rgbd(k):
        return o3d.geometry.RGBDImage.create_from_color_and_depth(
            o3d.io.read_image(frames[k][2]), o3d.io.read_image(frames[k][1]),
            depth_scale=a.depth_scale, depth_trunc=a.max_depth, convert_rgb_to_intensity=True)

    pose = np.eye(4)
    lines = [tum_line(frames[0][0], pose)]
    failed, seconds = 0, 0.0
    previous = rgbd(0)
    for k in range(1, len(frames)):
        current = rgbd(k)
        t0 = time.perf_counter()
        ok, trans, _ = o3d.pipelines.odometry.compute_rgbd_odometry(
            current, previous, intrinsic, np.eye(4), jacobian, option)
        seconds += time.perf_counter() - t0
        if ok:
            pose = pose @ trans  # trans maps the current frame into the previous one
        else:
            failed += 1
        lines.append(tum_line(frames[k][0], pose))
        previous = current
    with open(a.out, "w") as f:
        f.write("\n".join(lines) + "\n")
    pairs = max(1, len(frames) - 1)
    print(json.dumps({"frames": len(frames), "failed": failed, "seconds_per_pair": seconds / pairs}))


if __name__ == "__main__":
    sys.exit(main())
