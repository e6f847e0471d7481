#!/usr/bin/python3
"""Per-class score thresholds for guidance, chosen on validation rooms and written into the weights:

    /usr/bin/python3 models/calibrate.py --hida build/src/apps/hida --rooms VAL_DIR [--rooms ...] \
        [--scannet ../shared/data/scannet_scene0000/scene0000_01] \
        [--weights models/hida-ddunet-s.safetensors] [--write] [--json out.json]

Each room (ROOM/scan.ply, as scripts/make_training_data.sh writes them; TRACKED=1 for the
tracker's maps the daemon segments) and the ScanNet scene is segmented by the product
(`hida segment --model W`). A prediction is *right* when some ground-truth instance of the same
class overlaps it with IoU >= 0.25 (over the map's vertices, as the ScanNet benchmark counts).

Guidance names an object as certain when its score is above its class's certain threshold, as
"maybe" above the lower maybe threshold, and otherwise only as an obstacle. Per class and per
validation source (the simulated rooms pooled; the real scene on its own):

  * certain: the lowest threshold t such that the predictions scored above t are right at least
    --precision (0.9) of the time. In the simulated pool at least --min-support (5) predictions
    must lie above t, else the class is never certain (threshold 1.01). The real scene only
    raises thresholds: above its t, that scene's predictions of the class are right often enough,
    and at least --real-support (1) of them lie above it: a class the model has not once been
    right about in a real room is never named as certain there. The class's threshold is the
    larger of the two.
  * maybe: the same with --maybe-precision (0.5) and no real support needed (none above t is
    fine), never above the certain threshold.

--write stores them as JSON lists of 20 floats (kClasses order) in the weights file's metadata
(certain_thresholds, maybe_thresholds, thresholds_chosen_on); the tensors are written back
unchanged. The C++ side reads them in nn::Model and guidance::resolve_confidence.
"""

from __future__ import annotations

import argparse
import glob
import json
import math
import os
import subprocess
import sys
import tempfile
from typing import Dict, List, Tuple

import numpy as np

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
sys.path.insert(0, ROOT)
from models import dataset, safetensors_io  # noqa: E402

NEVER = 1.01       # above any sigmoid score: the class is never named at that level
IOU_RIGHT = 0.25   # the "real": IoU >= 0.25 with a ground-truth object of the same class


def segment(hida: str, cloud: str, weights: str, out: str) -> List[Tuple[int, float, np.ndarray]]:
    """(class index, score, mask over the map's vertices) of every instance `hida segment` finds."""
    r = subprocess.run([hida, "segment", cloud, "--model", weights, "--out", out],
                       capture_output=True, text=True)
    if r.returncode != 0:
        raise SystemExit(f"hida segment {cloud} failed:\n{r.stdout}\n{r.stderr}")
    txt = glob.glob(os.path.join(out, "*.txt"))
    assert len(txt) == 1, txt
    preds = []
    with open(txt[0]) as f:
        for line in f:
            mask_file, nyu40, score = line.split()
            mask = np.loadtxt(os.path.join(out, mask_file), dtype=np.int8) != 0
            preds.append((dataset.NYU40_OF_CLASS.index(int(nyu40)), float(score), mask))
    return preds


def outcomes(preds, room) -> List[Tuple[int, float, bool]]:
    """(class, score, right) per prediction against the room's ground truth."""
    sem, inst = room["sem"].astype(np.int64), room["inst"].astype(np.int64)
    out = []
    for cls, score, mask in preds:
        right = False
        for g in np.unique(inst[mask & (sem == cls) & (inst >= 0)]):
            truth = (inst == g) & (sem == cls)
            inter = int((truth & mask).sum())
            right |= inter / (int(truth.sum()) + int(mask.sum()) - inter) >= IOU_RIGHT
        out.append((cls, score, right))
    return out


def lowest_threshold(samples: List[Tuple[float, bool]], precision: float, min_support: int) -> float:
    """The lowest t with precision of {score > t} >= `precision` and at least min_support of them
    (min_support 0: an empty set is fine and t is the highest score when nothing qualifies)."""
    ordered = sorted(samples, key=lambda s: -s[0])
    best, right = None, 0
    for k, (score, ok) in enumerate(ordered, 1):
        right += ok
        below = ordered[k][0] if k < len(ordered) else 0.0
        if k >= max(min_support, 1) and right >= precision * k and below < score:
            best = below  # "score > below" keeps exactly these k
    if best is not None:
        return best
    if min_support == 0:
        return ordered[0][0] if ordered else 0.0
    return NEVER


def choose(sim: List[Tuple[int, float, bool]], real: List[Tuple[int, float, bool]],
           precision: float, min_support: int, real_support: int) -> List[float]:
    out = []
    for c in range(dataset.NUM_CLASSES):
        t = lowest_threshold([(s, ok) for k, s, ok in sim if k == c], precision, min_support)
        t_real = lowest_threshold([(s, ok) for k, s, ok in real if k == c], precision, real_support)
        # Rounded up: "score > t" must keep excluding the prediction t was taken from.
        out.append(math.ceil(float(max(t, t_real)) * 1e4) / 1e4)
    return out


def write_thresholds(weights: str, certain: List[float], maybe: List[float], chosen_on: str) -> None:
    tensors, meta = safetensors_io.load(weights)
    meta["certain_thresholds"] = json.dumps(certain)
    meta["maybe_thresholds"] = json.dumps(maybe)
    meta["thresholds_chosen_on"] = chosen_on
    tmp = weights + ".tmp"
    safetensors_io.save(tmp, tensors, meta)
    os.replace(tmp, weights)


def main():
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawTextHelpFormatter)
    p.add_argument("--hida", required=True)
    p.add_argument("--weights", default=os.path.join(ROOT, "models", "hida-ddunet-s.safetensors"))
    p.add_argument("--rooms", action="append", default=[], help="folder of room*/scan.ply (repeatable)")
    p.add_argument("--scannet", default=os.path.join(os.path.dirname(ROOT), "shared", "data", "scannet_scene0000",
                                                     "scene0000_01"))
    p.add_argument("--precision", type=float, default=0.9)
    p.add_argument("--maybe-precision", type=float, default=0.5)
    p.add_argument("--min-support", type=int, default=5)
    p.add_argument("--real-support", type=int, default=1,
                   help="right predictions in the real scene a class needs to be certain (with --scannet)")
    p.add_argument("--write", action="store_true", help="store the thresholds in --weights")
    p.add_argument("--json", default="")
    args = p.parse_args()

    work = tempfile.mkdtemp(prefix="hida-calibrate-")
    sim: List[Tuple[int, float, bool]] = []
    rooms = sorted(r for d in args.rooms for r in glob.glob(os.path.join(d, "room*", "scan.ply")))
    for i, ply in enumerate(rooms):
        room_dir = os.path.dirname(ply)
        res = outcomes(segment(args.hida, ply, args.weights, os.path.join(work, f"sim{i}")),
                       dataset.load_room(room_dir))
        sim += res
        print(f"{os.path.basename(room_dir)}: {len(res)} predictions, {sum(r for _, _, r in res)} right",
              flush=True)
    real: List[Tuple[int, float, bool]] = []
    if args.scannet:
        real = outcomes(segment(args.hida, args.scannet, args.weights, os.path.join(work, "scannet")),
                        dataset.load_scannet(args.scannet))
        print(f"{os.path.basename(os.path.normpath(args.scannet))}: {len(real)} predictions, "
              f"{sum(r for _, _, r in real)} right", flush=True)

    certain = choose(sim, real, args.precision, args.min_support, args.real_support if args.scannet else 0)
    maybe = [min(m, c) for m, c in zip(choose(sim, real, args.maybe_precision, args.min_support, 0), certain)]
    report: Dict[str, object] = {"weights": args.weights, "rooms": [os.path.dirname(r) for r in rooms],
                                 "scannet": args.scannet, "certain": certain, "maybe": maybe,
                                 "per_class": {}}
    print(f"{'class':16s} {'sim n/right':>11s} {'real n/right':>12s} {'certain':>8s} {'maybe':>6s}")
    for c, name in enumerate(dataset.CLASS_NAMES):
        s = [(sc, ok) for k, sc, ok in sim if k == c]
        r = [(sc, ok) for k, sc, ok in real if k == c]
        report["per_class"][name] = {"sim": s, "real": r}
        print(f"{name:16s} {len(s):5d}/{sum(ok for _, ok in s):<5d} {len(r):6d}/{sum(ok for _, ok in r):<5d} "
              f"{certain[c]:8.3f} {maybe[c]:6.3f}")
    named = [(k, sc, ok) for k, sc, ok in sim + real if sc > certain[k]]
    print(f"certain on validation: {sum(ok for *_, ok in named)} / {len(named)} right")
    if args.json:
        with open(args.json, "w") as f:
            json.dump(report, f, indent=1)
    if args.write:
        chosen_on = (f"models/calibrate.py: {len(rooms)} simulated rooms "
                     f"({', '.join(sorted({os.path.basename(r.rsplit('/', 2)[0]) for r in rooms}))}: "
                     f"{os.path.basename(os.path.dirname(rooms[0])) if rooms else '-'}.."
                     f"{os.path.basename(os.path.dirname(rooms[-1])) if rooms else '-'}) and "
                     f"{os.path.basename(os.path.normpath(args.scannet)) if args.scannet else 'no real scene'}; "
                     f"precision {args.precision} (maybe {args.maybe_precision}), IoU >= {IOU_RIGHT}, "
                     f"min support {args.min_support}, real support {args.real_support}")
        write_thresholds(args.weights, certain, maybe, chosen_on)
        print(f"wrote the thresholds into {args.weights}")


if __name__ == "__main__":
    main()
