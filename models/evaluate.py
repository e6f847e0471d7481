#!/usr/bin/python3
"""Evaluate trained DD-UNet weights in PyTorch: semantic accuracy / mIoU and ScanNet instance AP.

    /usr/bin/python3 models/evaluate.py --weights models/hida-ddunet-s.safetensors \
        --rooms models/train-data/heldout [--scannet ../shared/data/scannet_scene0000/scene0000_00]

This is the PyTorch-side measurement (models/reference network, no test-time augmentation).
Instances use models/clusters.py (vectorised approximation of PointGroup's ball-query BFS on the
original points, radius from the weights' metadata, and on the shifted points, 0.03 m),
ScoreNet scores, score > 0.09, > 100 points, mask-NMS 0.3,
then the ScanNet benchmark matching and AP of network.md section 7 (overlaps 0.50:0.05:0.90
for mAP, 0.50 for AP50, 0.25 for AP25). The product's own numbers come from `hida segment` +
`hida eval` (C++ exact clustering); both are reported in models/MODEL_CARD.md.
"""

from __future__ import annotations

import argparse
import glob
import json
import os
import sys

import numpy as np
import torch

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
sys.path.insert(0, ROOT)
from models import clusters, convert, dataset, fastconv, safetensors_io  # noqa: E402
from models.reference.ddunet import DDUNet  # noqa: E402
from models.reference.pointgroup import prepare_scene  # noqa: E402

OVERLAPS = list(np.arange(0.5, 0.95, 0.05)) + [0.25]
VALID_NYU = dataset.NYU40_OF_CLASS[2:]


def load_model(path: str) -> DDUNet:
    tensors, meta = safetensors_io.load(path)
    model = DDUNet(m=int(meta.get("m", 16)), levels=int(meta.get("levels", 5)),
                   score_input=meta.get("score_input", "semantic"))
    sd = model.state_dict()
    for k in sd:
        if k.endswith("num_batches_tracked"):
            continue
        sd[k] = torch.from_numpy(tensors[k])
    model.load_state_dict(sd)
    model.input_scale = float(meta.get("input_scale", 50))   # voxels per metre it was trained at
    model.cluster_radius = float(meta.get("cluster_radius", convert.cluster_radius_for(model.input_scale)))
    return model.eval()


def instances(model: DDUNet, out, xyz, sem_pred, offsets, radius, shifted_radius,
              score_thresh=0.09, npoint_thresh=100, nms_thresh=0.3):
    """Proposals from the original and the shifted points (ball radii in metres), ScoreNet,
    thresholds and mask-NMS; `sem_pred` and `offsets` may stand in for the network's outputs
    (models/diagnose.py puts ground truth there)."""
    batch = torch.zeros(len(xyz), dtype=torch.long)
    props = clusters.cluster(xyz, sem_pred, batch, radius) + \
        clusters.shifted_set(xyz + offsets, sem_pred, batch, shifted_radius)
    result = []
    if props:
        scores = model.score(out["features"], xyz, props).numpy()
        keep = [i for i, p in enumerate(props) if scores[i] > score_thresh and len(p) > npoint_thresh]
        keep.sort(key=lambda i: -scores[i])
        n = len(xyz)
        masks = np.zeros((len(keep), n), bool)
        for j, i in enumerate(keep):
            masks[j, props[i].numpy()] = True
        alive = np.ones(len(keep), bool)
        for j in range(len(keep)):
            if not alive[j]:
                continue
            inter = (masks[j + 1:] & masks[j]).sum(1)
            iou = inter / (masks[j + 1:].sum(1) + masks[j].sum() - inter)
            alive[j + 1:] &= ~(iou > nms_thresh)
            cls = int(sem_pred[props[keep[j]][0]])
            result.append({"mask": masks[j], "label": dataset.NYU40_OF_CLASS[cls],
                           "conf": float(scores[keep[j]])})
    return result


@torch.no_grad()
def predict(model: DDUNet, room):
    vin = prepare_scene(room["xyz"], room["rgb"], scale=model.input_scale)
    out = model(vin)
    sem_pred = out["semantic_logits"].argmax(1)
    return sem_pred.numpy(), instances(model, out, vin.extra["xyz_middle"], sem_pred, out["offsets"],
                                       model.cluster_radius, clusters.SHIFTED_RADIUS)


def gt_ids(room) -> np.ndarray:
    sem, inst = room["sem"].astype(np.int64), room["inst"].astype(np.int64)
    ids = np.zeros(len(sem), np.int64)
    ok = (inst >= 0) & (sem >= 2)
    ids[ok] = np.array(dataset.NYU40_OF_CLASS)[sem[ok]] * 1000 + inst[ok] + 1
    return ids


def assign(gt: np.ndarray, preds):
    """Per-scene ScanNet assignment: gt instances and predictions with their overlaps."""
    gts = {c: [] for c in VALID_NYU}
    for g in np.unique(gt[gt > 0]):
        c = int(g // 1000)
        if c in gts:
            gts[c].append({"id": int(g), "count": int((gt == g).sum()), "matched": []})
    gt_class = gt // 1000
    valid = np.isin(gt_class, VALID_NYU)
    out_preds = {c: [] for c in VALID_NYU}
    for k, p in enumerate(preds):
        c, mask = p["label"], p["mask"]
        if c not in out_preds or mask.sum() < 100:
            continue
        entry = {"n": int(mask.sum()), "conf": p["conf"], "void": int((mask & ~valid).sum()),
                 "overlaps": []}
        for g in gts[c]:
            inter = int((mask & (gt == g["id"])).sum())
            if inter > 0:
                iou = inter / (g["count"] + entry["n"] - inter)
                entry["overlaps"].append((g, iou, inter))
                g["matched"].append((entry, iou))
        out_preds[c].append(entry)
    return gts, out_preds


def average_precision(scenes):
    """scenes: list of (gts, preds) from assign(). Returns ap [classes, overlaps]."""
    ap = np.full((len(VALID_NYU), len(OVERLAPS)), np.nan)
    for ci, c in enumerate(VALID_NYU):
        for oi, t in enumerate(OVERLAPS):
            y_true, y_score, hard_fns, has_gt, has_pred = [], [], 0, False, False
            for gts, preds in scenes:
                gl = [g for g in gts[c] if g["count"] >= 100]
                pl = sorted(preds[c], key=lambda p: -p["conf"])
                has_gt |= bool(gl)
                has_pred |= bool(pl)
                claimed = set()
                for g in gl:
                    found = False
                    best = None
                    for p in pl:                     # prediction order: descending confidence
                        iou = next((o[1] for o in p["overlaps"] if o[0] is g), 0.0)
                        if id(p) in claimed or iou <= t:
                            continue
                        if not found:
                            found, best = True, p["conf"]
                            claimed.add(id(p))
                        else:
                            y_true.append(0)
                            y_score.append(min(best, p["conf"]))
                            best = max(best, p["conf"])
                    if found:
                        y_true.append(1)
                        y_score.append(best)
                    else:
                        hard_fns += 1
                for p in pl:
                    if any(o[1] > t for o in p["overlaps"]):
                        continue
                    small = sum(o[2] for o in p["overlaps"] if o[0]["count"] < 100)
                    if (p["void"] + small) / p["n"] > t:
                        continue
                    y_true.append(0)
                    y_score.append(p["conf"])
            if not has_gt:
                continue
            if not has_pred or not y_true:
                ap[ci, oi] = 0.0
                continue
            order = np.argsort(y_score, kind="stable")
            ys, yt = np.array(y_score)[order], np.array(y_true)[order]
            cum = np.cumsum(yt)
            _, first = np.unique(ys, return_index=True)
            n = len(ys)
            total_tp = cum[-1]
            prec, rec = [], []
            for i in first:
                tp_below = cum[i - 1] if i > 0 else 0
                tp = total_tp - tp_below
                fp = (n - i) - tp
                fn = tp_below + hard_fns
                prec.append(tp / (tp + fp) if tp + fp else 0.0)
                rec.append(tp / (tp + fn) if tp + fn else 0.0)
            prec.append(1.0)
            rec.append(0.0)
            r = np.array(rec)
            rp = np.concatenate([[r[0]], r, [0.0]])
            ap[ci, oi] = float(np.sum(np.array(prec) * (rp[:-2] - rp[2:]) / 2))
    return ap


def main():
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawTextHelpFormatter)
    p.add_argument("--weights", default=os.path.join(ROOT, "models", "hida-ddunet-s.safetensors"))
    p.add_argument("--rooms", default=os.path.join(ROOT, "models", "train-data", "heldout"))
    p.add_argument("--scannet", nargs="*", default=[])
    p.add_argument("--limit", type=int, default=0)
    p.add_argument("--json", default="")
    p.add_argument("--threads", type=int, default=2)
    args = p.parse_args()
    torch.set_num_threads(args.threads)
    fastconv.enable()
    model = load_model(args.weights)
    report = {}
    for name, scenes in (("sim", sorted(glob.glob(os.path.join(args.rooms, "room*")))),
                         ("scannet", args.scannet)):
        if args.limit:
            scenes = scenes[:args.limit]
        if not scenes:
            continue
        conf = np.zeros((20, 20), np.int64)
        assigned, recall_num, recall_den = [], 0, 0
        for d in scenes:
            room = dataset.load_scannet(d) if name == "scannet" else dataset.load_room(d)
            sem_pred, inst = predict(model, room)
            m = room["sem"] >= 0
            conf += np.bincount(room["sem"][m] * 20 + sem_pred[m], minlength=400).reshape(20, 20)
            gt = gt_ids(room)
            assigned.append(assign(gt, inst))
            covered = np.zeros(len(gt), bool)
            for i in inst:
                covered |= i["mask"]
            recall_num += int((covered & (gt > 0)).sum())
            recall_den += int((gt > 0).sum())
            print(f"{name} {os.path.basename(d)}: {len(sem_pred)} points, acc "
                  f"{np.trace(conf) / conf.sum():.3f} (running), {len(inst)} instances", flush=True)
        iou = np.diag(conf) / np.maximum(conf.sum(0) + conf.sum(1) - np.diag(conf), 1)
        present = conf.sum(1) > 0
        ap = average_precision(assigned)
        res = {"scenes": len(scenes), "accuracy": float(np.trace(conf) / conf.sum()),
               "miou": float(iou[present].mean()),
               "iou": {dataset.CLASS_NAMES[c]: float(iou[c]) for c in range(20) if present[c]},
               "mAP": float(np.nanmean(ap[:, :9])), "AP50": float(np.nanmean(ap[:, 0])),
               "AP25": float(np.nanmean(ap[:, 9])),
               "per_class_AP50": {dataset.CLASS_NAMES[ci + 2]: float(ap[ci, 0])
                                  for ci in range(len(VALID_NYU)) if not np.isnan(ap[ci, 0])},
               "furniture_point_recall": recall_num / max(recall_den, 1)}
        report[name] = res
        print(json.dumps({name: res}, indent=1), flush=True)
    if args.json:
        with open(args.json, "w") as f:
            json.dump(report, f, indent=1)


if __name__ == "__main__":
    main()
