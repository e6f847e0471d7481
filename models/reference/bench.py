#!/usr/bin/python3
"""PyTorch side of `hida bench engine` (run with Debian's /usr/bin/python3).

    bench.py make-weights OUT.safetensors [--m 16]     random DD-UNet weights + BN statistics
    bench.py time WEIGHTS.safetensors CLOUD.npy [--threads 2] [--repeats 3]

`time` runs the pure-PyTorch gather-GEMM-scatter reference (models/reference/sparse.py) of the
network in WEIGHTS on CLOUD (N x 6 float32 x y z r g b, or N x 3), under torch.no_grad with
the given thread count, and prints one JSON line: backbone+heads seconds (best of repeats,
input preparation excluded), voxels, points, and which BLAS torch's matmul runs on.
"""

import argparse
import json
import os
import sys
import time

import numpy as np
import torch

sys.path.insert(0, os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__)))))
from models import safetensors_io  # noqa: E402
from models.convert import build_reference, write_model  # noqa: E402
from models.reference.ddunet import DDUNet  # noqa: E402
from models.reference.pointgroup import prepare_scene  # noqa: E402


def make_weights(path, m):
    torch.manual_seed(1)
    net = DDUNet(m=m)
    for mod in net.modules():
        if isinstance(mod, torch.nn.BatchNorm1d):
            c = mod.num_features
            mod.weight.data = torch.rand(c) + 0.5
            mod.bias.data = (torch.rand(c) - 0.5) * 0.4
            mod.running_mean.data = (torch.rand(c) - 0.5) * 0.4
            mod.running_var.data = torch.rand(c) + 0.5
    write_model(net.state_dict(), net.hyper_parameters(), path, source="models/reference/bench.py")


def load_model(path):
    tensors, meta = safetensors_io.load(path)
    model = build_reference(meta)
    sd = {k: torch.from_numpy(v) for k, v in tensors.items()}
    missing, unexpected = model.load_state_dict(sd, strict=False)
    assert not unexpected and all(k.endswith("num_batches_tracked") for k in missing)
    return model.eval()


def blas_name():
    maps = open("/proc/self/maps").read()
    for lib in ("openblas", "libmkl", "libblis", "libblas"):
        if lib in maps:
            return lib
    return "unknown"


def time_model(weights, cloud, threads, repeats):
    torch.set_num_threads(threads)
    model = load_model(weights)
    v = np.load(cloud)
    rgb = v[:, 3:6].round().astype(np.uint8) if v.shape[1] >= 6 else np.full((len(v), 3), 128, np.uint8)
    vin = prepare_scene(v[:, :3].astype(np.float32), rgb)
    best = float("inf")
    with torch.no_grad():
        for _ in range(repeats):
            t0 = time.perf_counter()
            model(vin)  # builds its rulebooks afresh (they live on the tensor made inside)
            best = min(best, time.perf_counter() - t0)
    print(json.dumps({"seconds": best, "voxels": int(len(vin.coords)), "points": int(len(v)),
                      "threads": torch.get_num_threads(), "blas": blas_name()}))


def main():
    ap = argparse.ArgumentParser()
    sub = ap.add_subparsers(dest="cmd", required=True)
    mk = sub.add_parser("make-weights")
    mk.add_argument("out")
    mk.add_argument("--m", type=int, default=16)
    tm = sub.add_parser("time")
    tm.add_argument("weights")
    tm.add_argument("cloud")
    tm.add_argument("--threads", type=int, default=2)
    tm.add_argument("--repeats", type=int, default=3)
    a = ap.parse_args()
    if a.cmd == "make-weights":
        make_weights(a.out, a.m)
    else:
        time_model(a.weights, a.cloud, a.threads, a.repeats)


if __name__ == "__main__":
    main()
