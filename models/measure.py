#!/usr/bin/python3
"""The model card's measurements, with the product's own tools:

    /usr/bin/python3 models/measure.py --hida build/src/apps/hida \
        [--weights models/hida-ddunet-s.safetensors] [--rooms models/train-data/heldout] \
        [--agreement 3] [--json out.json]

1. Held-out simulated rooms: `hida segment ROOM.ply --model W` for every room, then one pooled
   `hida eval --json` (ScanNet protocol: mAP, AP50, AP25, per-class).
2. The real ScanNet room (/work/shared/data/scannet_scene0000/scene0000_00 unless --scannet):
   `hida segment` + `hida eval`, and the class-agnostic recall of furniture points (share of
   the points of annotated objects of the 18 instance classes that fall in some predicted
   instance).
3. Engine vs PyTorch on the trained weights: `hida net` against models/reference on the first
   --agreement held-out rooms: share of points with the same semantic argmax, and the largest
   offset difference.
"""

from __future__ import annotations

import argparse
import glob
import json
import os
import subprocess
import sys
import tempfile

import numpy as np
import torch

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
sys.path.insert(0, ROOT)
from models import dataset, evaluate, fastconv  # noqa: E402
from models.reference.pointgroup import prepare_scene  # noqa: E402

SCANNET = "/work/shared/data/scannet_scene0000/scene0000_00"


def run(cmd):
    r = subprocess.run(cmd, capture_output=True, text=True)
    if r.returncode != 0:
        raise SystemExit(f"{' '.join(cmd)} failed ({r.returncode}):\n{r.stdout}\n{r.stderr}")
    return r.stdout


def eval_json(hida, pred, gt):
    out = run([hida, "eval", "--pred", pred, "--gt", gt, "--json"])
    return json.loads(out[out.index("{"):])


def furniture_recall(pred_dir, scene, gt_ids):
    covered = np.zeros(len(gt_ids), bool)
    with open(os.path.join(pred_dir, scene + ".txt")) as f:
        for line in f:
            mask = np.loadtxt(os.path.join(pred_dir, line.split()[0]), dtype=np.int64)
            covered |= mask != 0
    real = np.isin(gt_ids // 1000, evaluate.VALID_NYU)
    return float((covered & real).sum() / max(real.sum(), 1))


def main():
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawTextHelpFormatter)
    p.add_argument("--hida", required=True)
    p.add_argument("--weights", default=os.path.join(ROOT, "models", "hida-ddunet-s.safetensors"))
    p.add_argument("--rooms", default=os.path.join(ROOT, "models", "train-data", "heldout"))
    p.add_argument("--scannet", default=SCANNET)
    p.add_argument("--agreement", type=int, default=3)
    p.add_argument("--limit", type=int, default=0)
    p.add_argument("--json", default="")
    args = p.parse_args()
    report = {"weights": args.weights}
    work = tempfile.mkdtemp(prefix="hida-measure-")
    rooms = sorted(glob.glob(os.path.join(args.rooms, "room*", "scan.ply")))
    if args.limit:
        rooms = rooms[:args.limit]
    if rooms:
        links, pred = os.path.join(work, "sim_gt"), os.path.join(work, "sim_pred")
        os.makedirs(links)
        for r in rooms:
            name = os.path.basename(os.path.dirname(r))
            os.symlink(os.path.abspath(r), os.path.join(links, name + ".ply"))
            print(run([args.hida, "segment", os.path.join(links, name + ".ply"), "--model",
                       args.weights, "--out", pred]).strip(), flush=True)
        report["sim_heldout"] = eval_json(args.hida, pred, links)
        report["sim_heldout"]["rooms"] = [os.path.basename(os.path.dirname(r)) for r in rooms]
        print(json.dumps(report["sim_heldout"]), flush=True)
    if args.scannet:
        pred = os.path.join(work, "scannet_pred")
        print(run([args.hida, "segment", args.scannet, "--model", args.weights, "--out", pred]).strip())
        res = eval_json(args.hida, pred, args.scannet)
        scene = os.path.basename(os.path.normpath(args.scannet))
        res["furniture_point_recall"] = furniture_recall(
            pred, scene, evaluate.gt_ids(dataset.load_scannet(args.scannet)))
        report["scannet"] = res
        print(json.dumps(res), flush=True)
    if args.agreement and rooms:
        torch.set_num_threads(2)
        fastconv.enable()
        model = evaluate.load_model(args.weights)
        agree, total, worst = 0, 0, 0.0
        for r in rooms[:args.agreement]:
            npz = os.path.join(work, "net.npz")
            run([args.hida, "net", "--weights", args.weights, "--cloud", r, "--out", npz])
            eng = np.load(npz)
            room = dataset.load_room(os.path.dirname(r))
            with torch.no_grad():
                out = model(prepare_scene(room["xyz"], room["rgb"], scale=model.input_scale))
            ref_sem = out["semantic_logits"].argmax(1).numpy()
            agree += int((eng["semantic_logits"].argmax(1) == ref_sem).sum())
            total += len(ref_sem)
            worst = max(worst, float(np.abs(eng["offsets"] - out["offsets"].numpy()).max()))
        report["engine_vs_pytorch"] = {"rooms": min(len(rooms), args.agreement), "points": total,
                                       "semantic_agreement": agree / total,
                                       "max_offset_diff_m": worst}
        print(json.dumps(report["engine_vs_pytorch"]), flush=True)
    if args.json:
        with open(args.json, "w") as f:
            json.dump(report, f, indent=1)


if __name__ == "__main__":
    main()
