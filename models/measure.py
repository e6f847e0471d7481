#!/usr/bin/python3
"""The model card's measurements, with the product's own tools:

    /usr/bin/python3 models/measure.py --hida build/src/apps/hida \
        [--weights models/hida-ddunet-s.safetensors] [--rooms models/train-data/heldout-cad] \
        [--scannet DIR ...] [--agreement 3] [--json out.json]

1. Held-out simulated rooms: `hida segment ROOM.ply --model W` for every room, then one pooled
   `hida eval --json` (ScanNet protocol: mAP, AP50, AP25, per-class).
2. The real ScanNet rooms (scene0000_00 and scene0000_01 of the shared data unless --scannet):
   `hida segment` + `hida eval` (AP, AP50, AP25), and from the same predictions
   - furniture_point_recall: share of the points of annotated objects of the 18 instance classes
     that fall in some predicted instance;
   - furniture_in_own_class: share of those points that fall in a predicted instance of their
     own class;
   - confident_precision: share of the predictions of score >= 0.5 that match a real object
     (IoU >= 0.25, same class);
   - mIoU of the semantic argmax over the 20 classes, from the PyTorch reference of the same
     weights (the engine agrees with it to within the agreement measured in 3.).
   Goals (issue #28): AP50 >= 30 % in each room, furniture_in_own_class >= 50 %,
   confident_precision >= 60 %; printed as `goal ...` lines.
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

SCANNET_ROOT = os.path.join(os.path.dirname(ROOT), "shared", "data", "scannet_scene0000")
SCANNET = [os.path.join(SCANNET_ROOT, "scene0000_00"), os.path.join(SCANNET_ROOT, "scene0000_01")]


def run(cmd):
    r = subprocess.run(cmd, capture_output=True, text=True)
    if r.returncode != 0:
        raise SystemExit(f"{' '.join(cmd)} failed ({r.returncode}):\n{r.stdout}\n{r.stderr}")
    return r.stdout


def eval_json(hida, pred, gt):
    out = run([hida, "eval", "--pred", pred, "--gt", gt, "--json"])
    return json.loads(out[out.index("{"):])


def predictions(pred_dir, scene):
    """(mask, nyu40 label, score) of every predicted instance of a ScanNet submission."""
    out = []
    with open(os.path.join(pred_dir, scene + ".txt")) as f:
        for line in f:
            name, label, score = line.split()[:3]
            mask = np.loadtxt(os.path.join(pred_dir, name), dtype=np.int64) != 0
            out.append((mask, int(label), float(score)))
    return out


def real_room_measures(preds, gt_ids, min_score=0.5, min_iou=0.25):
    real = np.isin(gt_ids // 1000, evaluate.VALID_NYU)
    covered = np.zeros(len(gt_ids), bool)
    own_class = np.zeros(len(gt_ids), bool)
    confident = matched = 0
    for mask, label, score in preds:
        covered |= mask
        own_class |= mask & (gt_ids // 1000 == label)
        if score < min_score:
            continue
        confident += 1
        ids, counts = np.unique(gt_ids[mask & (gt_ids // 1000 == label)], return_counts=True)
        for g, inter in zip(ids, counts):
            union = mask.sum() + (gt_ids == g).sum() - inter
            if g > 0 and inter / union >= min_iou:
                matched += 1
                break
    n = max(real.sum(), 1)
    return {"furniture_point_recall": float((covered & real).sum() / n),
            "furniture_in_own_class": float((own_class & real).sum() / n),
            "confident_predictions": confident,
            "confident_precision": matched / confident if confident else 1.0}


def semantic_miou(model, room):
    with torch.no_grad():
        sem_pred, _ = evaluate.predict(model, room)
    sem = room["sem"].astype(np.int64)
    ious = []
    for c in range(len(dataset.CLASS_NAMES)):
        gt_c, pred_c = sem == c, (sem_pred == c) & (sem >= 0)
        if gt_c.any():
            ious.append((gt_c & pred_c).sum() / (gt_c | pred_c).sum())
    return float(np.mean(ious))


def goal(name, value, unit, op, target):
    ok = value >= target if op == ">=" else value <= target
    print(f"goal {name}: {value:.1f} {unit} (target {op} {target}) {'ok' if ok else 'short'}", flush=True)


def main():
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawTextHelpFormatter)
    p.add_argument("--hida", required=True)
    p.add_argument("--weights", default=os.path.join(ROOT, "models", "hida-ddunet-s.safetensors"))
    p.add_argument("--rooms", default=os.path.join(ROOT, "models", "train-data", "heldout-cad"),
                   help="held-out simulated rooms (scripts/make_training_data.sh 5000 5019 with CATALOGUE=1)")
    p.add_argument("--scannet", action="append", default=None,
                   help="a real ScanNet scene folder (repeatable; default scene0000_00 and _01)")
    p.add_argument("--threads", type=int, default=1, help="PyTorch threads for the mIoU pass")
    p.add_argument("--agreement", type=int, default=3)
    p.add_argument("--limit", type=int, default=0)
    p.add_argument("--json", default="")
    args = p.parse_args()
    if args.scannet is None:
        args.scannet = [d for d in SCANNET if os.path.isdir(d)]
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
    model = None
    for scene_dir in args.scannet:
        scene = os.path.basename(os.path.normpath(scene_dir))
        pred = os.path.join(work, "scannet_pred_" + scene)
        print(run([args.hida, "segment", scene_dir, "--model", args.weights, "--out", pred]).strip())
        res = eval_json(args.hida, pred, scene_dir)
        room = dataset.load_scannet(scene_dir)
        res.update(real_room_measures(predictions(pred, scene), evaluate.gt_ids(room)))
        if model is None:
            torch.set_num_threads(args.threads)
            fastconv.enable()
            model = evaluate.load_model(args.weights)
        res["mIoU"] = semantic_miou(model, room)
        report.setdefault("scannet", {})[scene] = res
        print(scene, json.dumps({k: v for k, v in res.items() if k != "classes"}), flush=True)
    if args.agreement and rooms:
        torch.set_num_threads(args.threads)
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
    if "sim_heldout" in report:
        goal("sim_heldout_ap50", 100 * report["sim_heldout"]["AP50"], "%", ">=", 55)
    for scene, res in report.get("scannet", {}).items():
        goal(f"{scene}_ap50", 100 * res["AP50"], "%", ">=", 30)
        goal(f"{scene}_furniture_in_own_class", 100 * res["furniture_in_own_class"], "%", ">=", 50)
        goal(f"{scene}_confident_precision", 100 * res["confident_precision"], "%", ">=", 60)
    if args.json:
        with open(args.json, "w") as f:
            json.dump(report, f, indent=1)


if __name__ == "__main__":
    main()
