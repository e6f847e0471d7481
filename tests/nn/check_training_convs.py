#!/usr/bin/python3
"""The training convolutions (models/fastconv.py) against the reference (models/reference).

    /usr/bin/python3 tests/nn/check_training_convs.py

fastconv computes every sparse conv as one gather-GEMM and its input gradient through the
transposed rulebook (no scatter-add). Both paths must give the same outputs AND the same
parameter gradients: in float64 they agree to 1e-9 of each tensor's scale, so what remains
in float32 training is rounding. A DD-UNet with 5 levels on a random sparse scene (ten
thousand voxels in a 48 x 48 x 24 box), BatchNorm in training mode, a loss on both heads.
Exit 77 (CTest: skipped) without torch.
"""

import os
import sys

os.environ.setdefault("OMP_NUM_THREADS", "1")
try:
    import torch
except ImportError:
    sys.exit(77)

sys.path.insert(0, os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__)))))
from models import fastconv  # noqa: E402
from models.reference.ddunet import DDUNet  # noqa: E402
from models.reference.sparse import voxelize_mean  # noqa: E402


def main() -> int:
    torch.manual_seed(0)
    torch.set_num_threads(1)
    coords = torch.cat([torch.zeros(12000, 1, dtype=torch.long),
                        torch.randint(0, 48, (12000, 2)), torch.randint(0, 24, (12000, 1))], 1)
    vin = voxelize_mean(coords, torch.randn(12000, 6, dtype=torch.float64), (48, 48, 24), 1)
    model = DDUNet(m=8).double().train()
    diffs = fastconv.differences(model, vin)
    failures = [f"{n}: relative difference {d:.2e}" for n, d in diffs.items() if d > 1e-9]
    gradients = sum(n.startswith("gradient") for n in diffs)
    print(f"{vin.coords.shape[0]} voxels, outputs and {gradients} parameter gradients compared")
    for f in failures:
        print("FAIL " + f)
    return 1 if failures or gradients < 100 else 0

if __name__ == "__main__":
    sys.exit(main())
