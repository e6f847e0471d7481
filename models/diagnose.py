#!/usr/bin/python3
"""Where trained weights lose instance AP, and which clustering radii suit them (PyTorch).

    /usr/bin/python3 models/diagnose.py --weights models/hida-ddunet-s.safetensors \
        --rooms models/train-data/tracked/heldout --oracle
    /usr/bin/python3 models/diagnose.py --rooms models/train-data/val \
        --radii 0.03,0.03 0.075,0.075 0.075,0.03

--oracle: AP with ground truth put in place of the semantic classes, of the offsets, and of both
(each ground-truth offset points at its instance's mean), so the output that costs the most AP
is the one to work on. --rotations 0,180: test-time augmentation, the class probabilities and
offsets averaged over the network run on the room turned by each angle (degrees) about z.
--confusion: per class, the share of its labelled points the network gives it and the two
classes it gives the rest instead (a class lost to a look-alike part, e.g. a desk's drawer
pedestal to cabinet, needs other work than one lost to the wall). --radii ORIGINAL,SHIFTED: AP
with those ball-query radii (metres) on the original and the shifted points. Choose radii on rooms that are neither trained on nor reported
(e.g. seeds 6000-6019, scripts/make_training_data.sh 6000 6019 models/train-data/val), then
measure the held-out rooms once. Everything else is models/evaluate.py's instance path
(evaluate.instances).
"""

from __future__ import annotations

import argparse
import glob
import os
import sys

import numpy as np
import torch

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
sys.path.insert(0, ROOT)
from models import clusters, dataset, evaluate, fastconv  # noqa: E402
from models.reference.pointgroup import prepare_scene  # noqa: E402


def rotation_average(model, room, out, angles):
    """Classes from the class probabilities and offsets averaged over the network run on the
    room turned by each angle (degrees) about z; offsets are turned back first. `out` is the
    unturned room's output, reused for 0."""
    unturned, prob, off = out, 0, 0
    for deg in angles:
        c, s = np.cos(np.radians(deg)), np.sin(np.radians(deg))
        rot = np.array([[c, -s, 0], [s, c, 0], [0, 0, 1]], np.float32)
        out = unturned if deg % 360 == 0 else \
            model(prepare_scene(room["xyz"] @ rot.T, room["rgb"], scale=model.input_scale))
        prob = prob + torch.softmax(out["semantic_logits"], 1)
        off = off + out["offsets"] @ torch.from_numpy(rot)   # row vectors: R^T o
    return prob.argmax(1), off / len(angles)


def main():
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawTextHelpFormatter)
    p.add_argument("--weights", default=os.path.join(ROOT, "models", "hida-ddunet-s.safetensors"))
    p.add_argument("--rooms", default=os.path.join(ROOT, "models", "train-data", "heldout"))
    p.add_argument("--radii", nargs="*", default=[], help="ORIGINAL,SHIFTED in metres")
    p.add_argument("--oracle", action="store_true")
    p.add_argument("--rotations", default="", help="degrees about z, comma-separated")
    p.add_argument("--confusion", action="store_true")
    p.add_argument("--limit", type=int, default=0)
    p.add_argument("--threads", type=int, default=1)
    a = p.parse_args()
    torch.set_num_threads(a.threads)
    fastconv.enable()
    model = evaluate.load_model(a.weights)
    own = (model.cluster_radius, clusters.SHIFTED_RADIUS)
    # name -> (radii, where the classes come from, where the offsets come from)
    variants = {f"radii {own[0]:g} / {own[1]:g} m (the weights')": (own, "net", "net")}
    for r in a.radii:
        o, s = (float(x) for x in r.split(","))
        variants[f"radii {o:g} / {s:g} m"] = ((o, s), "net", "net")
    if a.oracle:
        variants["ground-truth classes"] = (own, "gt", "net")
        variants["ground-truth offsets"] = (own, "net", "gt")
        variants["ground-truth classes and offsets"] = (own, "gt", "gt")
    angles = [float(x) for x in a.rotations.split(",")] if a.rotations else []
    if angles:
        variants[f"averaged over rotations {a.rotations} deg"] = (own, "rotations", "rotations")
    rooms = sorted(glob.glob(os.path.join(a.rooms, "room*")))[: a.limit or None]
    scenes = {k: [] for k in variants}
    n_cls = len(dataset.CLASS_NAMES)
    confusion = np.zeros((n_cls, n_cls), np.int64)   # [ground truth, predicted] point counts
    with torch.no_grad():
        for d in rooms:
            room = dataset.load_room(d)
            vin = prepare_scene(room["xyz"], room["rgb"], scale=model.input_scale)
            out = model(vin)
            xyz, sem, off = vin.extra["xyz_middle"], out["semantic_logits"].argmax(1), out["offsets"]
            gt_sem = torch.from_numpy(room["sem"].astype(np.int64))
            labelled = gt_sem >= 0
            confusion += np.bincount((gt_sem[labelled] * n_cls + sem[labelled]).numpy(),
                                     minlength=n_cls * n_cls).reshape(n_cls, n_cls)
            gt_sem = torch.where(gt_sem >= 0, gt_sem, sem)   # unlabelled points keep the prediction
            gt_off = off.clone()
            for i in np.unique(room["inst"][room["inst"] >= 0]):
                m = torch.from_numpy(room["inst"] == i)
                gt_off[m] = xyz[m].mean(0) - xyz[m]
            outputs = {"net": (sem, off), "gt": (gt_sem, gt_off)}
            if angles:
                outputs["rotations"] = rotation_average(model, room, out, angles)
            gt = evaluate.gt_ids(room)
            for k, ((r, rs), sem_from, off_from) in variants.items():
                inst = evaluate.instances(model, out, xyz, outputs[sem_from][0], outputs[off_from][1], r, rs)
                scenes[k].append(evaluate.assign(gt, inst))
            print(f"{os.path.basename(d)}", flush=True)
    print(f"\n{len(rooms)} rooms of {a.rooms}, weights {a.weights}")
    for k, sc in scenes.items():
        ap = evaluate.average_precision(sc)
        print(f"{k:40s} mAP {np.nanmean(ap[:, :9]) * 100:5.1f}  AP50 {np.nanmean(ap[:, 0]) * 100:5.1f}"
              f"  AP25 {np.nanmean(ap[:, 9]) * 100:5.1f} %")
    if a.confusion:
        print("\nclass: share of its points predicted as itself; the two classes most of the rest go to")
        for c, name in enumerate(dataset.CLASS_NAMES):
            total = confusion[c].sum()
            if total == 0:
                continue
            others = [o for o in np.argsort(-confusion[c]) if o != c and confusion[c, o] > 0][:2]
            rest = ", ".join(f"{dataset.CLASS_NAMES[o]} {confusion[c, o] / total * 100:.0f} %" for o in others)
            print(f"  {name:15s} {confusion[c, c] / total * 100:5.1f} % of {total:8d} points; {rest}")


if __name__ == "__main__":
    main()
