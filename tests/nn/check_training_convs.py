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

    def run():
        model.zero_grad()
        out = model(vin)
        (out["semantic_logits"].square().mean() + out["offsets"].square().mean()).backward()
        grads = {n: p.grad.clone() for n, p in model.named_parameters() if p.grad is not None}
        return out["semantic_logits"].detach(), out["offsets"].detach(), grads

    fastconv.disable()
    ref = run()
    fastconv.enable()
    fast = run()
    fastconv.disable()

    def rel(a, b):
        return float((a - b).abs().max() / (a.abs().max() + 1e-30))

    failures = []
    for name, a, b in (("semantic_logits", ref[0], fast[0]), ("offsets", ref[1], fast[1])):
        if rel(a, b) > 1e-9:
            failures.append(f"{name}: relative difference {rel(a, b):.2e}")
    if ref[2].keys() != fast[2].keys():
        failures.append("different parameters received gradients")
    checked = 0
    for n, g in ref[2].items():
        # A bias followed by BatchNorm has an exact gradient of zero: only its rounding shows.
        if g.abs().max() < 1e-12 * max(float(h.abs().max()) for h in ref[2].values()):
            continue
        checked += 1
        if rel(g, fast[2][n]) > 1e-9:
            failures.append(f"gradient of {n}: relative difference {rel(g, fast[2][n]):.2e}")
    print(f"{vin.coords.shape[0]} voxels, outputs and {checked} parameter gradients compared")
    for f in failures:
        print("FAIL " + f)
    return 1 if failures or checked < 100 else 0


if __name__ == "__main__":
    sys.exit(main())
