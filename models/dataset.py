"""Training data for HIDA's network: simulated rooms (`hida sim` scan.ply) -> labelled crops.

A room is the labelled fused map `hida sim --seed N --out DIR` writes as DIR/scan.ply (what a
perfect tracker hands to perception: L515 noise, holes, partial views), with per-point NYU40
`semantic` and `instance`. It is cached once as DIR/scan.npz (xyz, rgb, class index, instance).

Labels follow PointGroup's ScanNet preparation (network.md section 7):
  * semantic: NYU40 id -> benchmark class index 0..19, everything else (ceiling, ...) -> -100;
  * instance: 0..K-1 for points of the 18 instance classes, -100 for wall, floor, unlabelled.

A training sample is PointGroup's trainMerge recipe (data/scannetv2_inst.py), sized for a CPU:
centre, random flip of x, rotation about z, a random linear jitter (3x3 matrix + N(0, 0.1)),
a random scale, a random crop (a box of at most `crop_m` metres in x/y around a random point --
an object point with probability `object_centre` --
shrunk until it holds at most `max_points` points; a CPU cannot afford whole rooms), elastic distortion of the voxel coordinates (PointGroup's two
passes: granularity 6 and 20 voxels, magnitude 40 and 160), colour augmentation (contrast and
brightness per crop, N(0, 0.1) per point), and offset targets = instance centroid (of the
cropped points, in the augmented metric frame) minus point. The network's input features are [r, g, b, x, y, z] with xyz the augmented
metric coordinates, as at test time.
"""

from __future__ import annotations

import os
from typing import Dict, List, Optional, Sequence

import numpy as np

# NYU40 id of each benchmark class index (labels.hpp kClasses, network.md section 7).
NYU40_OF_CLASS = [1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12, 14, 16, 24, 28, 33, 34, 36, 39]
CLASS_NAMES = ["wall", "floor", "cabinet", "bed", "chair", "sofa", "table", "door", "window",
               "bookshelf", "picture", "counter", "desk", "curtain", "refrigerator",
               "shower curtain", "toilet", "sink", "bathtub", "otherfurniture"]
IGNORE = -100
NUM_CLASSES = 20
_CLASS_OF_NYU40 = np.full(256, IGNORE, np.int64)
_CLASS_OF_NYU40[NYU40_OF_CLASS] = np.arange(20)

_PLY_TYPES = {"char": "i1", "uchar": "u1", "int8": "i1", "uint8": "u1", "short": "<i2",
              "ushort": "<u2", "int16": "<i2", "uint16": "<u2", "int": "<i4", "uint": "<u4",
              "int32": "<i4", "uint32": "<u4", "float": "<f4", "float32": "<f4",
              "double": "<f8", "float64": "<f8"}


def read_ply_vertices(path: str) -> np.ndarray:
    """Vertex table of a binary little-endian PLY with scalar vertex properties (as HIDA's
    write_ply and `hida sim` produce) as a numpy structured array."""
    with open(path, "rb") as f:
        data = f.read()
    end = data.find(b"end_header\n")
    if not data.startswith(b"ply\n") or end < 0:
        raise ValueError(f"{path}: not a PLY file (no 'ply' magic or no end_header)")
    lines = data[:end].decode("ascii", "replace").splitlines()
    if "format binary_little_endian 1.0" not in lines:
        raise ValueError(f"{path}: only binary_little_endian PLY is supported here")
    fields, count, in_vertex = [], None, False
    for line in lines:
        words = line.split()
        if words[:1] == ["element"]:
            if in_vertex:
                break
            in_vertex = words[1] == "vertex"
            count = int(words[2]) if in_vertex else count
        elif words[:1] == ["property"] and in_vertex:
            if words[1] == "list":
                raise ValueError(f"{path}: list property in the vertex element")
            fields.append((words[2], _PLY_TYPES[words[1]]))
    if count is None:
        raise ValueError(f"{path}: no vertex element")
    dtype = np.dtype(fields)
    body = end + len(b"end_header\n")
    if len(data) - body < count * dtype.itemsize:
        raise ValueError(f"{path}: truncated ({count} vertices of {dtype.itemsize} bytes "
                         f"declared, {len(data) - body} bytes present)")
    return np.frombuffer(data, dtype=dtype, count=count, offset=body)


def labels_from_nyu40(semantic_nyu40: np.ndarray, instance_ids: np.ndarray):
    """(class index per point, instance index per point) as PointGroup's training labels."""
    sem = _CLASS_OF_NYU40[np.clip(semantic_nyu40.astype(np.int64), 0, 255)]
    sem[(semantic_nyu40 < 0) | (semantic_nyu40 > 255)] = IGNORE
    inst = np.full(len(sem), IGNORE, np.int64)
    valid = (sem >= 2) & (instance_ids > 0)
    _, inst[valid] = np.unique(instance_ids[valid], return_inverse=True)
    return sem, inst


def load_room(room_dir: str) -> Dict[str, np.ndarray]:
    """scan.ply of a simulated room (cached as scan.npz): xyz float32, rgb uint8, sem, inst."""
    cache = os.path.join(room_dir, "scan.npz")
    if os.path.exists(cache):
        with np.load(cache) as z:
            return {k: z[k] for k in z.files}
    v = read_ply_vertices(os.path.join(room_dir, "scan.ply"))
    xyz = np.stack([v["x"], v["y"], v["z"]], 1).astype(np.float32)
    rgb = np.stack([v["red"], v["green"], v["blue"]], 1).astype(np.uint8)
    sem, inst = labels_from_nyu40(v["semantic"], v["instance"])
    room = {"xyz": xyz, "rgb": rgb, "sem": sem.astype(np.int16), "inst": inst.astype(np.int32)}
    np.savez(cache + ".tmp.npz", **room)
    os.replace(cache + ".tmp.npz", cache)
    return room


def load_scannet(scene_dir: str) -> Dict[str, np.ndarray]:
    """A ScanNet scene in the shared-data layout (<scene>_vert_all.npy etc.)."""
    name = os.path.basename(os.path.normpath(scene_dir))
    vert = np.load(os.path.join(scene_dir, f"{name}_vert_all.npy"))
    sem, inst = labels_from_nyu40(np.load(os.path.join(scene_dir, f"{name}_sem_label_all.npy")),
                                  np.load(os.path.join(scene_dir, f"{name}_ins_label_all.npy")))
    return {"xyz": vert[:, :3].astype(np.float32), "rgb": vert[:, 3:6].astype(np.uint8),
            "sem": sem.astype(np.int16), "inst": inst.astype(np.int32)}


def room_dirs(root: str, seeds: Sequence[int]) -> List[str]:
    out = []
    for s in seeds:
        d = os.path.join(root, f"room{s:05d}")
        if os.path.exists(os.path.join(d, "scan.ply")) or os.path.exists(os.path.join(d, "scan.npz")):
            out.append(d)
    return out


# ---- augmentation -------------------------------------------------------------------------

def _blur(noise: np.ndarray) -> np.ndarray:
    """PointGroup's elastic smoothing: a 3-tap box filter (zero padded) along x, y, z, twice."""
    for _ in range(2):
        for axis in range(3):
            p = np.pad(noise, [(1, 1) if a == axis else (0, 0) for a in range(3)])
            n = noise.shape[axis]
            noise = (p.take(range(0, n), axis) + p.take(range(1, n + 1), axis)
                     + p.take(range(2, n + 2), axis)) / 3.0
    return noise


def _trilinear(grid: np.ndarray, coords: np.ndarray) -> np.ndarray:
    """Sample grid [X, Y, Z] at fractional grid coordinates [N, 3] (clamped)."""
    hi = np.array(grid.shape) - 1
    c = np.clip(coords, 0, hi - 1e-6)
    i0 = np.floor(c).astype(np.int64)
    t = c - i0
    out = np.zeros(len(c), np.float32)
    for dx in (0, 1):
        for dy in (0, 1):
            for dz in (0, 1):
                w = (t[:, 0] if dx else 1 - t[:, 0]) * (t[:, 1] if dy else 1 - t[:, 1]) * \
                    (t[:, 2] if dz else 1 - t[:, 2])
                out += w * grid[i0[:, 0] + dx, i0[:, 1] + dy, i0[:, 2] + dz]
    return out


def elastic(x: np.ndarray, gran: float, mag: float, rng: np.random.Generator) -> np.ndarray:
    """PointGroup's elastic distortion of voxel coordinates x [N, 3] (granularity `gran`
    voxels, magnitude `mag` voxels)."""
    extent = x.max(0) - x.min(0)
    shape = (extent // gran).astype(int) + 3
    lo = x.min(0)
    disp = []
    for _ in range(3):
        noise = rng.standard_normal(shape).astype(np.float32)
        disp.append(_blur(noise))
    g = (x - lo) / gran
    return x + mag * np.stack([_trilinear(d, g) for d in disp], 1)


def augment(room: Dict[str, np.ndarray], rng: np.random.Generator, crop_m: float = 4.0,
            max_points: int = 40000, scale_range=(0.9, 1.1), elastic_on: bool = True,
            min_points: int = 2000, object_centre: float = 0.8,
            scale: float = 50.0, colour_dropout: float = 0.0) -> Optional[Dict[str, np.ndarray]]:
    """One augmented, cropped training sample (see the module docstring), or None when the crop
    holds too few labelled points."""
    xyz = room["xyz"].astype(np.float64)
    xyz = xyz - xyz.mean(0)
    m = np.eye(3) + rng.standard_normal((3, 3)) * 0.1      # PointGroup's jitter
    m[0, 0] *= rng.choice([-1, 1])                          # flip x
    theta = rng.uniform(0, 2 * np.pi)
    rot = np.array([[np.cos(theta), np.sin(theta), 0], [-np.sin(theta), np.cos(theta), 0],
                    [0, 0, 1]])
    m = m @ rot * rng.uniform(*scale_range)
    xyz_middle = xyz @ m                                     # row vectors, as PointGroup
    # crop: a box (x, y) around a random point, shrunk until it holds at most max_points points
    # (as PointGroup's crop: the 2 cm density the network sees at test time is kept)
    # centred on an object point with probability `object_centre` (rooms are mostly wall and
    # floor; a CPU budget cannot wait for the network to find the furniture by chance)
    objects = np.nonzero(room["inst"] >= 0)[0]
    pick = objects if len(objects) and rng.random() < object_centre else np.arange(len(xyz))
    centre = xyz_middle[pick[rng.integers(len(pick))], :2]
    dist = np.abs(xyz_middle[:, :2] - centre).max(1)
    half = crop_m / 2
    while True:
        idx = np.nonzero(dist <= half)[0]
        if len(idx) <= max_points:
            break
        half *= 0.9
    sem = room["sem"][idx].astype(np.int64)
    if len(idx) < min_points or (sem != IGNORE).sum() < min_points // 2:
        return None
    inst = room["inst"][idx].astype(np.int64)
    # re-index instances of the crop and compute centroid targets
    valid = inst >= 0
    inst_out = np.full(len(idx), IGNORE, np.int64)
    offsets = np.zeros((len(idx), 3), np.float32)
    if valid.any():
        uniq, inv = np.unique(inst[valid], return_inverse=True)
        inst_out[valid] = inv
        pts = xyz_middle[idx][valid]
        cnt = np.bincount(inv, minlength=len(uniq)).astype(np.float64)
        cen = np.stack([np.bincount(inv, pts[:, a], len(uniq)) for a in range(3)], 1) / cnt[:, None]
        offsets[valid] = (cen[inv] - pts).astype(np.float32)
    rgb = room["rgb"][idx].astype(np.float32) / 127.5 - 1.0
    rgb = rgb * rng.uniform(0.8, 1.2) + rng.uniform(-0.1, 0.1)   # contrast, brightness
    rgb = rgb + rng.standard_normal(rgb.shape).astype(np.float32) * 0.1
    if rng.random() < colour_dropout:   # the whole crop grey: shape must carry the class alone
        rgb[:] = 0.0
    vox = xyz_middle[idx] * scale
    if elastic_on:   # PointGroup's two passes, in voxels of 1/scale metres (6, 40 and 20, 160 at 50)
        vox = elastic(vox, max(6 * scale // 50, 1), 40 * scale / 50, rng)
        vox = elastic(vox, max(20 * scale // 50, 1), 160 * scale / 50, rng)
    vox = vox - vox.min(0)
    return {"voxel": vox.astype(np.int64), "xyz_middle": xyz_middle[idx].astype(np.float32),
            "rgb": rgb.astype(np.float32), "sem": sem, "inst": inst_out, "offsets": offsets}
