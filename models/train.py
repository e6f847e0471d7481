#!/usr/bin/python3
"""Train HIDA's DD-UNet-S (models/reference/ddunet.py) on simulated rooms, on a CPU.

    nice -n 5 nohup /usr/bin/python3 models/train.py --minutes 70 \
        > models/checkpoints/train.log 2>&1 &

Data: rooms made by scripts/make_training_data.sh (`hida sim` scan.ply per seed) under
models/train-data/roomNNNNN/, or under each of several --data folders (a seed's exact-pose map
and its tracker's map may sit in two folders; both are used); the training seeds are
--train-seeds (default 1000-1999). Held-out seeds (5000-5019) and the demo room (seed 1) are
refused.

Losses (PointGroup, network.md section 3): semantic cross-entropy over the 20 classes (ignore
-100; class c weighted (median frequency / frequency of c)^--balance, frequencies counted over
the training rooms, so wall and floor -- 86 % of the points -- do not drown the furniture), offset L1 (sum over axes, mean over instance points) + direction loss (negative cosine),
then, in the last --score-minutes, ScoreNet on clusters of the shifted points (models/
clusters.py) with PointGroup's soft IoU target (BCE, fg 0.75 / bg 0.25), backbone frozen.
Optimiser: Adam, --lr after a linear --warmup, cosine decay over the point phase, then a
constant --score-lr for ScoreNet;
--batch crops per step.

Resumable: the latest state (model, optimiser, step, elapsed time, RNG) is saved to
--out/last.pt every --save-minutes and at the end; a rerun continues from it. The shipped weights
are exported (models/convert.write_model: safetensors with the architecture metadata) every
--export-minutes and at the end. One progress line per --log-every steps.
"""

from __future__ import annotations

import argparse
import math
import os
import sys
import time

import numpy as np
import torch
import torch.nn.functional as F

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
sys.path.insert(0, ROOT)
from models import dataset, fastconv, safetensors_io  # noqa: E402
from models.convert import write_model  # noqa: E402
from models.reference.ddunet import DDUNet  # noqa: E402
from models.reference.sparse import voxelize_mean  # noqa: E402

HELD_OUT = set(range(5000, 5020)) | {1}


def parse_seeds(text: str):
    seeds = []
    for part in text.split(","):
        a, _, b = part.partition("-")
        seeds.extend(range(int(a), int(b or a) + 1))
    return seeds


def make_batch(samples):
    """Voxelises a list of augmented samples (dataset.augment) into one VoxelInput."""
    coords, feats, sem, inst, offs, xyz, inst_base = [], [], [], [], [], [], 0
    for b, s in enumerate(samples):
        coords.append(np.concatenate([np.full((len(s["voxel"]), 1), b), s["voxel"]], 1))
        feats.append(np.concatenate([s["rgb"], s["xyz_middle"]], 1))
        sem.append(s["sem"])
        i = s["inst"].copy()
        i[i >= 0] += inst_base                      # instance ids unique over the batch
        inst_base = max(inst_base, int(i.max()) + 1) if (i >= 0).any() else inst_base
        inst.append(i)
        offs.append(s["offsets"])
        xyz.append(s["xyz_middle"])
    coords = torch.from_numpy(np.concatenate(coords)).long()
    shape = np.maximum(coords[:, 1:].max(0)[0].numpy() + 1, 128)
    vin = voxelize_mean(coords, torch.from_numpy(np.concatenate(feats)).float(),
                        tuple(int(v) for v in shape), len(samples))
    vin.extra.update(sem=torch.from_numpy(np.concatenate(sem)).long(),
                     inst=torch.from_numpy(np.concatenate(inst)).long(),
                     offsets=torch.from_numpy(np.concatenate(offs)).float(),
                     xyz_middle=torch.from_numpy(np.concatenate(xyz)).float(),
                     batch=coords[:, 0])
    return vin


def class_weights(dirs, power):
    """(median frequency / frequency)^power per class over the rooms' labelled points, clipped
    to [0.05, 10]; classes absent from the rooms get the largest weight present."""
    counts = np.zeros(dataset.NUM_CLASSES)
    for d in dirs:
        sem = dataset.load_room(d)["sem"]
        counts += np.bincount(sem[sem >= 0], minlength=dataset.NUM_CLASSES)
    freq = counts / max(counts.sum(), 1)
    present = freq > 0
    w = np.ones(dataset.NUM_CLASSES)
    if power > 0 and present.any():
        w[present] = (np.median(freq[present]) / freq[present]) ** power
        w[~present] = w[present].max()
    return torch.tensor(np.clip(w, 0.05, 10.0), dtype=torch.float32)


def point_losses(out, vin, weight):
    sem, inst, gt = vin.extra["sem"], vin.extra["inst"], vin.extra["offsets"]
    semantic = F.cross_entropy(out["semantic_logits"], sem, weight=weight,
                               ignore_index=dataset.IGNORE)
    valid = (inst >= 0).float()
    n = valid.sum() + 1e-6
    pred = out["offsets"]
    l1 = ((pred - gt).abs().sum(1) * valid).sum() / n
    gt_dir = gt / (gt.norm(dim=1, keepdim=True) + 1e-8)
    pred_dir = pred / (pred.norm(dim=1, keepdim=True) + 1e-8)
    direction = (-(gt_dir * pred_dir).sum(1) * valid).sum() / n
    return semantic, l1, direction


def score_loss(model, out, vin):
    """ScoreNet on clusters of the shifted predicted points (PointGroup's training recipe)."""
    from models import clusters as cl
    sem_pred = out["semantic_logits"].argmax(1)
    xyz = vin.extra["xyz_middle"]
    shifted = xyz + out["offsets"].detach()
    props = cl.shifted_set(shifted, sem_pred, vin.extra["batch"])
    if not props:
        return None, 0
    inst = vin.extra["inst"]
    n_inst = int(inst.max()) + 1 if (inst >= 0).any() else 0
    if n_inst == 0:
        return None, 0
    inst_count = torch.bincount(inst[inst >= 0], minlength=n_inst).float()
    ious = []
    for p in props:
        li = inst[p]
        li = li[li >= 0]
        if li.numel() == 0:
            ious.append(0.0)
            continue
        inter = torch.bincount(li, minlength=n_inst).float()
        iou = inter / (inst_count + p.numel() - inter)
        ious.append(float(iou.max()))
    target = torch.clamp((torch.tensor(ious) - 0.25) / 0.5, 0, 1)
    scores = model.score(out["features"].detach(), xyz, props)
    return F.binary_cross_entropy(scores.clamp(1e-6, 1 - 1e-6), target), len(props)


def semantic_metrics(logits, sem):
    pred = logits.argmax(1)
    m = sem != dataset.IGNORE
    return float((pred[m] == sem[m]).float().mean()) if m.any() else float("nan")


class Trainer:
    def __init__(self, args):
        self.args = args
        os.makedirs(args.out, exist_ok=True)
        self.seeds = [s for s in parse_seeds(args.train_seeds) if s not in HELD_OUT]
        self.model = DDUNet(m=args.m)
        self.opt = torch.optim.Adam(self.model.parameters(), lr=args.lr)
        self.step, self.elapsed, self.score_elapsed, self.schedule_start = 0, 0.0, 0.0, 0.0
        self.schedule_step = 0     # the step the current schedule (and its warm-up) began
        self.rng = np.random.default_rng(args.seed)
        self.last = os.path.join(args.out, "last.pt")
        self.init_source = ""
        if args.init and not os.path.exists(self.last):
            # Weights only (a shipped export has no optimiser state): Adam starts afresh, so
            # the warm-up protects the weights from its first, unscaled steps.
            from models.evaluate import load_model
            init = load_model(args.init)
            self.model.load_state_dict(init.state_dict())
            self.init_source = safetensors_io.load(args.init)[1].get("source", args.init)
            print(f"initialised from {args.init}: {self.init_source}", flush=True)
        if os.path.exists(self.last):
            ck = torch.load(self.last, map_location="cpu")
            self.model.load_state_dict(ck["model"])
            self.opt.load_state_dict(ck["optimizer"])
            self.step, self.elapsed = ck["step"], ck["elapsed"]
            self.score_elapsed = ck.get("score_elapsed", 0.0)
            self.rng.bit_generator.state = ck["rng"]
            self.schedule_start = ck.get("schedule_start", 0.0)
            self.schedule_step = ck.get("schedule_step", 0)
            self.init_source = ck.get("init_source", "")
            print(f"resumed from {self.last}: step {self.step}, {self.elapsed / 60:.1f} min",
                  flush=True)
            if args.reset_head:
                # The wall/floor-dominated first phase drives the classifier's furniture logits
                # so far down that it recovers only slowly; the backbone is kept.
                self.model.linear.reset_parameters()
                self.opt = torch.optim.Adam(self.model.parameters(), lr=args.lr)
                self.schedule_start, self.schedule_step = self.elapsed, self.step
                print("semantic head and optimiser reset; learning-rate schedule restarted",
                      flush=True)
            elif args.restart_schedule:
                self.schedule_start, self.schedule_step = self.elapsed, self.step
                print("learning-rate schedule restarted (warm restart from --lr)", flush=True)

    def rooms(self):
        # A seed may have a room in several folders (its exact-pose map and its tracker's map):
        # both are trained on, as two views of the same room.
        dirs = [d for root in self.args.data for d in dataset.room_dirs(root, self.seeds)]
        if not dirs:
            raise SystemExit(f"no training rooms under {', '.join(self.args.data)} "
                             "for the training seeds")
        return dirs

    def sample(self, dirs):
        while True:
            room = dataset.load_room(dirs[self.rng.integers(len(dirs))])
            s = dataset.augment(room, self.rng, crop_m=self.args.crop, scale=self.args.scale,
                                max_points=self.args.max_points,
                                object_centre=self.args.object_centre,
                                elastic_on=bool(self.args.elastic),
                                colour_dropout=self.args.colour_dropout)
            if s is not None:
                return s

    def save(self):
        ck = {"model": self.model.state_dict(), "optimizer": self.opt.state_dict(),
              "step": self.step, "elapsed": self.elapsed, "score_elapsed": self.score_elapsed,
              "schedule_start": self.schedule_start, "schedule_step": self.schedule_step,
              "rng": self.rng.bit_generator.state, "init_source": self.init_source,
              "args": vars(self.args)}
        torch.save(ck, self.last + ".tmp")
        os.replace(self.last + ".tmp", self.last)

    def export(self):
        a = self.args
        src = (f"HIDA DD-UNet-S trained on simulated rooms (hida sim seeds {a.train_seeds}), "
               f"step {self.step}, {self.elapsed / 60:.0f} min CPU training")
        if self.init_source:
            src += f"; initialised from: {self.init_source}"
        tmp = a.export + ".tmp"
        write_model(self.model.state_dict(), self.model.hyper_parameters(), tmp, src,
                    input_scale=a.scale)
        os.replace(tmp, a.export)
        print(f"exported {a.export} (step {self.step})", flush=True)

    def run(self):
        a = self.args
        fastconv.enable()
        torch.set_num_threads(a.threads)
        dirs = self.rooms()
        weight, weighted_rooms = class_weights(dirs, a.balance), len(dirs)
        print(f"{len(dirs)} training rooms; budget {a.minutes} min "
              f"({a.score_minutes} min ScoreNet)", flush=True)
        print("class weights: " + ", ".join(f"{n} {w:.2f}" for n, w in
                                            zip(dataset.CLASS_NAMES, weight.tolist())), flush=True)
        budget = a.minutes * 60
        last_save = last_export = time.time()
        t_prev = time.time()
        hist = []
        while self.elapsed < budget:
            scoring = self.elapsed >= budget - a.score_minutes * 60
            if self.step % 25 == 0:
                dirs = self.rooms()              # the generator may still be adding rooms
                if len(dirs) >= 2 * weighted_rooms:
                    # Frequencies from a handful of rooms are noise (a class seen twice hits the
                    # 10x cap): recount each time the rooms have doubled.
                    weight, weighted_rooms = class_weights(dirs, a.balance), len(dirs)
                    print(f"class weights recounted over {len(dirs)} rooms: " + ", ".join(
                        f"{n} {w:.2f}" for n, w in zip(dataset.CLASS_NAMES, weight.tolist())), flush=True)
            vin = make_batch([self.sample(dirs) for _ in range(a.batch)])
            point_budget = budget - a.score_minutes * 60
            if scoring:
                lr = a.score_lr
            else:
                t = (self.elapsed - self.schedule_start) / max(point_budget - self.schedule_start, 1)
                lr = a.lr * (0.5 * (1 + math.cos(math.pi * min(1.0, t))) if a.cosine else 1.0)
                lr *= min(1.0, (self.step - self.schedule_step + 1) / max(a.warmup, 1))
            for g in self.opt.param_groups:
                g["lr"] = lr
            self.model.train()
            if scoring:
                # backbone frozen (BN statistics too): only the ScoreNet branch learns
                for name, mod in self.model.named_children():
                    if not name.startswith("score"):
                        mod.eval()
                with torch.no_grad():
                    out = self.model(vin)
                loss, n_props = score_loss(self.model, out, vin)
                sem_l = l1 = dirl = torch.tensor(0.0)
                if loss is not None:
                    # set_to_none: Adam must skip the frozen parameters, not step them on
                    # their momentum with a zero gradient
                    self.opt.zero_grad(set_to_none=True)
                    loss.backward()
                    self.opt.step()
            else:
                out = self.model(vin)
                sem_l, l1, dirl = point_losses(out, vin, weight)
                loss = sem_l + l1 + dirl
                n_props = 0
                self.opt.zero_grad()
                loss.backward()
                torch.nn.utils.clip_grad_norm_(self.model.parameters(), a.clip)
                self.opt.step()
            now = time.time()
            self.elapsed += now - t_prev
            if scoring:
                self.score_elapsed += now - t_prev
            t_prev = now
            self.step += 1
            hist.append([float(sem_l), float(l1), float(dirl),
                         float(loss) if loss is not None else float("nan"),
                         semantic_metrics(out["semantic_logits"].detach(), vin.extra["sem"])])
            if self.step % a.log_every == 0:
                h = np.nanmean(np.array(hist), 0)
                hist = []
                done = self.elapsed / budget
                print(f"step {self.step:6d} [{'#' * int(20 * done):<20s}] "
                      f"{self.elapsed / 60:6.1f}/{a.minutes} min "
                      f"{'score' if scoring else 'point'} lr {lr:.2e} "
                      f"sem {h[0]:.3f} off_l1 {h[1]:.3f} dir {h[2]:.3f} "
                      f"{'score_bce' if scoring else 'loss'} {h[3]:.3f} acc {h[4]:.3f} "
                      f"voxels {vin.coords.shape[0]} props {n_props}", flush=True)
            if now - last_save > a.save_minutes * 60:
                self.save()
                last_save = now
            if now - last_export > a.export_minutes * 60:
                self.export()
                last_export = now
        self.save()
        self.export()


def main():
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawTextHelpFormatter)
    p.add_argument("--data", action="append",
                   help="folder of roomNNNNN/ (repeatable; default models/train-data)")
    p.add_argument("--train-seeds", default="1000-1999")
    p.add_argument("--out", default=os.path.join(ROOT, "models", "checkpoints"))
    p.add_argument("--export", default=os.path.join(ROOT, "models", "hida-ddunet-s.safetensors"))
    p.add_argument("--minutes", type=float, default=65, help="total training budget")
    p.add_argument("--score-minutes", type=float, default=10,
                   help="last part of the budget spent on ScoreNet (0: none)")
    p.add_argument("--m", type=int, default=16)
    p.add_argument("--batch", type=int, default=1)
    p.add_argument("--scale", type=float, default=50.0,
                   help="voxels per metre (PointGroup: 50 = 2 cm; written into the export)")
    p.add_argument("--crop", type=float, default=4.0, help="largest crop box edge, metres")
    p.add_argument("--max-points", type=int, default=16000, help="per crop")
    p.add_argument("--lr", type=float, default=3e-3,
                   help="Adam peak; the paper's 0.001 is for ~100k steps at batch 8")
    p.add_argument("--warmup", type=int, default=100, help="steps of linear learning-rate warm-up")
    p.add_argument("--cosine", type=int, default=1, help="cosine learning-rate decay (0: off)")
    p.add_argument("--clip", type=float, default=10.0, help="gradient-norm clip")
    p.add_argument("--balance", type=float, default=0.5,
                   help="class weight (median frequency / frequency)^balance (0: unweighted)")
    p.add_argument("--object-centre", type=float, default=0.8,
                   help="share of crops centred on an object point")
    p.add_argument("--restart-schedule", action="store_true",
                   help="on resume: start a new cosine schedule from --lr over the rest of the budget")
    p.add_argument("--elastic", type=int, default=1,
                   help="PointGroup's elastic distortion (0: off; it halves how fast a short "
                        "CPU run fits, measured in the model card)")
    p.add_argument("--init", default="",
                   help="start from an exported model's weights (.safetensors), e.g. the "
                        "shipped one, when no last.pt is in --out")
    p.add_argument("--reset-head", action="store_true",
                   help="on resume: re-initialise the semantic head and Adam, restart the schedule")
    p.add_argument("--colour-dropout", type=float, default=0.0,
                   help="share of crops whose colour is replaced by grey (real rooms' colours differ "
                        "from any simulator's)")
    p.add_argument("--score-lr", type=float, default=5e-3, help="ScoreNet phase (constant)")
    p.add_argument("--threads", type=int, default=1,
                   help="1 is fastest on a shared, oversubscribed 2-core machine")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--save-minutes", type=float, default=5)
    p.add_argument("--export-minutes", type=float, default=15)
    p.add_argument("--log-every", type=int, default=10)
    args = p.parse_args()
    args.data = args.data or [os.path.join(ROOT, "models", "train-data")]
    bad = [s for s in parse_seeds(args.train_seeds) if s in HELD_OUT]
    if bad:
        print(f"note: seeds {bad} are held out (evaluation / demo) and are skipped", flush=True)
    Trainer(args).run()


if __name__ == "__main__":
    main()
