#!/usr/bin/python3
"""Full-size cross-check of the C++ engine against the pure-PyTorch sparse reference.

    /usr/bin/python3 tests/nn/check_full_scene.py HIDA_EXE WORKDIR [SCENE_NPY]

On the real ScanNet room (../shared/data/scannet_scene0000, 81 369 points; not copied):
1. DD-UNet-S with random weights and BatchNorm statistics, saved as a zip-format .pth;
2. PointGroup (7 levels, m=16) with PointGroup's exact state-dict names and spconv 1.x shapes,
   saved in the legacy (pre-1.6) torch format with a 'module.' prefix;
both converted with models/convert.py, run through `hida net --features` and through the
reference; semantic_logits, offsets and features must agree within 1e-4 of the output's scale.
Exit 77 (CTest: skipped) when torch or the shared data is missing.
"""

import os
import subprocess
import sys
import time

# One thread for torch and OpenBLAS: on a shared 2-core machine, OpenMP's spinning threads
# make a 2-thread reference many times slower than a 1-thread one.
os.environ.setdefault("OMP_NUM_THREADS", "1")
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

try:
    import numpy as np
    import torch
except ImportError:
    # CI (CI=true) installs python3-torch: there a missing one is a failure, not a skip.
    sys.exit(1 if os.environ.get("CI") == "true" else 77)

ROOT = os.path.abspath(os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", ".."))
sys.path.insert(0, ROOT)
from models import convert  # noqa: E402
from models.reference.ddunet import DDUNet  # noqa: E402
from models.reference.pointgroup import PointGroup, prepare_scene  # noqa: E402

DEFAULT_SCENE = os.path.join(ROOT, "..", "shared", "data", "scannet_scene0000", "scene0000_00",
                             "scene0000_00_vert_all.npy")


def randomise_bn(model, g):
    for mod in model.modules():
        if isinstance(mod, torch.nn.BatchNorm1d):
            c = mod.num_features
            mod.weight.data = torch.rand(c, generator=g) + 0.5
            mod.bias.data = (torch.rand(c, generator=g) - 0.5) * 0.4
            mod.running_mean.data = (torch.rand(c, generator=g) - 0.5) * 0.4
            mod.running_var.data = torch.rand(c, generator=g) + 0.5


def main():
    exe, work = sys.argv[1], sys.argv[2]
    scene = sys.argv[3] if len(sys.argv) > 3 else DEFAULT_SCENE
    if not os.path.exists(scene):
        print(f"{scene} not found (the shared data folder)")
        return 1 if os.environ.get("CI") == "true" else 77
    os.makedirs(work, exist_ok=True)
    torch.set_num_threads(1)
    v = np.load(scene)
    xyz, rgb = v[:, :3].astype(np.float32), v[:, 3:6].round().astype(np.uint8)
    g = torch.Generator().manual_seed(0)
    torch.manual_seed(0)
    cases = [("ddunet-s", DDUNet(m=16), {}), ("pointgroup", PointGroup(m=16, levels=7),
                                               {"_use_new_zipfile_serialization": False})]
    worst = 0.0
    for name, model, save_kw in cases:
        randomise_bn(model, g)
        model.eval()
        pth = os.path.join(work, f"{name}.pth")
        sd = model.state_dict()
        if name == "pointgroup":  # as PointGroup's checkpoint_save wrote them (DataParallel)
            sd = {"module." + k: t for k, t in sd.items()}
        torch.save(sd, pth, **save_kw)
        weights = os.path.join(work, f"{name}.safetensors")
        assert convert.main([pth, weights]) == 0
        out = os.path.join(work, f"{name}.npz")
        t0 = time.time()
        subprocess.run([exe, "net", "--weights", weights, "--cloud", scene, "--out", out,
                        "--features"], check=True)
        t_cpp = time.time() - t0
        t0 = time.time()
        with torch.no_grad():
            ref = model(prepare_scene(xyz, rgb))
        t_ref = time.time() - t0
        got = np.load(out)
        for key in ("semantic_logits", "offsets", "features"):
            r = ref[key].numpy()
            err = np.abs(got[key] - r).max() / max(np.abs(r).max(), 1e-12)
            worst = max(worst, err)
            print(f"{name} {key} {list(r.shape)}: max error {err:.2e} of scale "
                  f"{np.abs(r).max():.3g}")
        print(f"{name}: hida net {t_cpp:.2f} s (process, incl. load), reference {t_ref:.2f} s")
    print(f"worst relative error {worst:.2e} (bound 1e-4)")
    return 0 if worst <= 1e-4 else 1


if __name__ == "__main__":
    sys.exit(main())
