#!/usr/bin/python3
"""Convert a PointGroup / HIDA PyTorch checkpoint to the safetensors file the C++ engine loads.

    /usr/bin/python3 models/convert.py CHECKPOINT.pth OUT.safetensors [--score-input semantic]

Reads both torch formats (legacy pre-1.6 pickle and the zip archive) with torch.load on the CPU.
Accepts a bare state_dict or a dict holding one under 'state_dict', 'model_state_dict', 'model'
or 'net' (plus an optional 'hida_config' dict of hyper-parameters); strips a 'module.' prefix.

The architecture is detected from the keys and shapes:
  * 'unet.deconv_sem.2.weight' present -> "ddunet" (models/reference/ddunet.py names);
  * 'unet.deconv.2.weight' present     -> "pointgroup";
  m and in_channels from input_conv.0.weight [3,3,3,Cin,m], levels from the deepest 'unet.u.'
  nesting, classes from linear.weight, block_reps from unet.blocks.block*.
The state dict is then loaded strictly into the reference model of that shape, so every name and
shape is checked. Sparse-conv weights must be spconv 1.x RSCK [k,k,k,Cin,Cout]; a file whose conv
weights are all transposed (spconv 2.x RSKC [k,k,k,Cout,Cin]) is detected and transposed.
num_batches_tracked entries are dropped; everything is written as float32 with the hyper-
parameters in the metadata (see write_model).
"""

from __future__ import annotations

import argparse
import os
import re
import sys
from typing import Dict, Mapping, Optional

import numpy as np

sys.path.insert(0, os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
from models import safetensors_io  # noqa: E402

FORMAT = "hida-nn/1"


def cluster_radius_for(input_scale: float) -> float:
    """The clustering's ball-query radius on the original points, in metres: 1.5 voxels,
    PointGroup's 0.03 m at its scale 50 (2 cm voxels); at this product's scale 20, 0.075 m
    (tuned, models/MODEL_CARD.md). The shifted points keep 0.03 m (clusters.SHIFTED_RADIUS)."""
    return 1.5 / input_scale


def write_model(state_dict: Mapping[str, "object"], hyper_parameters: Mapping[str, str],
                path: str, source: str = "", input_scale: float = 50.0) -> None:
    """Writes a reference model's state dict + hyper-parameters (model.hyper_parameters());
    input_scale is the voxels per metre the weights were trained at, and sets the clustering
    radius they are used with (cluster_radius_for)."""
    tensors = {}
    for name, t in state_dict.items():
        if name.endswith("num_batches_tracked"):
            continue
        a = t.detach().cpu().numpy() if hasattr(t, "detach") else np.asarray(t)
        tensors[name] = a.astype(np.float32)
    meta = {"format": FORMAT, "weight_layout": "RSCK", "bn_eps": "0.0001",
            "input_scale": f"{input_scale:g}", "use_coords": "1",
            "cluster_radius": f"{cluster_radius_for(input_scale):g}"}
    meta.update({k: str(v) for k, v in hyper_parameters.items()})
    if source:
        meta["source"] = source
    safetensors_io.save(path, tensors, meta)


def _state_dict(obj) -> Dict[str, "object"]:
    if isinstance(obj, Mapping):
        for key in ("state_dict", "model_state_dict", "model", "net"):
            if key in obj and isinstance(obj[key], Mapping):
                obj = obj[key]
                break
    if not isinstance(obj, Mapping) or not obj:
        raise ValueError("the checkpoint holds no state dict (a pickled full model is not "
                         "supported: save model.state_dict())")
    out = {}
    for k, v in obj.items():
        if not hasattr(v, "shape"):
            raise ValueError(f"entry '{k}' is not a tensor")
        out[k[len("module."):] if k.startswith("module.") else k] = v
    return out


def detect(sd: Mapping[str, "object"], config: Optional[Mapping] = None) -> Dict[str, str]:
    config = dict(config or {})
    if "input_conv.0.weight" not in sd:
        raise ValueError("no 'input_conv.0.weight': not a PointGroup/HIDA checkpoint")
    w = sd["input_conv.0.weight"]
    if tuple(w.shape[:3]) != (3, 3, 3):
        raise ValueError(f"input_conv.0.weight has shape {list(w.shape)}, expected [3,3,3,Cin,m]"
                         " (spconv 1.x); KRSC/[Cout,k,k,k,Cin] layouts are not supported")
    if "unet.deconv_sem.2.weight" in sd:
        arch = "ddunet"
    elif "unet.deconv.2.weight" in sd:
        arch = "pointgroup"
    else:
        raise ValueError("neither 'unet.deconv.2.weight' (PointGroup) nor "
                         "'unet.deconv_sem.2.weight' (DD-UNet) present")
    depth = max(len(re.match(r"unet\.((?:u\.)*)", k).group(1)) // 2
                for k in sd if k.startswith("unet."))
    reps = len({m.group(1) for k in sd for m in [re.match(r"unet\.blocks\.block(\d+)\.", k)] if m})
    a, b = int(w.shape[3]), int(w.shape[4])
    hp = {"architecture": arch, "levels": str(depth + 1), "block_reps": str(reps),
          "classes": str(int(sd["linear.weight"].shape[0]))}
    # spconv 2.x RSKC stores [k,k,k,Cout,Cin]: input_conv would read [3,3,3,m,6]
    hp["m"], hp["in_channels"] = (str(b), str(a)) if a <= b else (str(a), str(b))
    hp["score_input"] = str(config.get("score_input",
                                       "semantic" if arch == "ddunet" else "backbone"))
    return hp


def build_reference(hp: Mapping[str, str]):
    from models.reference.ddunet import DDUNet
    from models.reference.pointgroup import PointGroup
    kw = dict(m=int(hp["m"]), levels=int(hp["levels"]), in_channels=int(hp["in_channels"]),
              classes=int(hp["classes"]), block_reps=int(hp["block_reps"]))
    if hp["architecture"] == "ddunet":
        return DDUNet(score_input=hp["score_input"], **kw)
    return PointGroup(**kw)


def check_and_fix_layout(sd: Dict[str, "object"], model) -> str:
    """Strict name/shape check against the reference; transposes an all-RSKC file."""
    expected = model.state_dict()
    for k in expected:   # absent in checkpoints from PyTorch < 0.4.1; unused at inference
        if k.endswith("num_batches_tracked") and k not in sd:
            sd[k] = expected[k]
    missing = sorted(set(expected) - set(sd))
    unexpected = sorted(set(sd) - set(expected))
    if missing or unexpected:
        raise ValueError(f"names do not match the detected architecture: missing {missing[:8]}"
                         f"{' ...' if len(missing) > 8 else ''}, unexpected {unexpected[:8]}"
                         f"{' ...' if len(unexpected) > 8 else ''}")
    convs = [k for k, v in expected.items() if v.dim() == 5]
    wrong = [k for k in convs if tuple(sd[k].shape) != tuple(expected[k].shape)]
    if wrong:
        swapped = all(tuple(sd[k].shape) == tuple(expected[k].transpose(3, 4).shape)
                      for k in convs)
        if not swapped:
            k = wrong[0]
            raise ValueError(f"'{k}' has shape {list(sd[k].shape)}, expected "
                             f"{list(expected[k].shape)} (spconv 1.x RSCK)")
        for k in convs:
            sd[k] = sd[k].transpose(3, 4).contiguous()
        layout = "RSKC"
    else:
        layout = "RSCK"
    for k, v in expected.items():
        if tuple(sd[k].shape) != tuple(v.shape):
            raise ValueError(f"'{k}' has shape {list(sd[k].shape)}, expected {list(v.shape)}")
    model.load_state_dict(sd, strict=True)
    return layout


def convert(checkpoint: str, out: str, score_input: Optional[str] = None) -> Dict[str, str]:
    import torch
    obj = torch.load(checkpoint, map_location="cpu")
    sd = _state_dict(obj)
    config = dict(obj.get("hida_config", {})) if isinstance(obj, Mapping) else {}
    if score_input:
        config["score_input"] = score_input
    hp = detect(sd, config)
    model = build_reference(hp)
    layout = check_and_fix_layout(sd, model)
    hp = model.hyper_parameters()
    write_model(model.state_dict(), hp, out, source=os.path.basename(checkpoint))
    hp["source_layout"] = layout
    return hp


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("checkpoint")
    ap.add_argument("out")
    ap.add_argument("--score-input", choices=["semantic", "offset"],
                    help="DD-UNet only: decoder whose features feed ScoreNet (default semantic)")
    args = ap.parse_args(argv)
    try:
        hp = convert(args.checkpoint, args.out, args.score_input)
    except (ValueError, OSError, RuntimeError) as e:
        print(f"convert.py: error: {args.checkpoint}: {e}", file=sys.stderr)
        return 1
    print(f"{args.out}: " + " ".join(f"{k}={v}" for k, v in sorted(hp.items())))
    return 0


if __name__ == "__main__":
    sys.exit(main())
