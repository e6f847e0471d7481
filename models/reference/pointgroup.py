"""PointGroup (Jiang et al. 2020) in plain PyTorch, with PointGroup's exact state-dict names.

Module tree and names follow dvlab-research/PointGroup model/pointgroup/pointgroup.py @ a41c2cd
(network.md section 2): `input_conv.0`, `unet.[u.]*{blocks,conv,deconv,blocks_tail}`,
`output_layer.0`, `linear`, `offset.{0,1}`, `offset_linear`, `score_unet`, `score_outputlayer.0`,
`score_linear`. A PointGroup checkpoint loads into `PointGroup(m=16, levels=7)` with
load_state_dict(strict=True); 499 entries (377 for levels=5).

Also here: the building blocks shared with the dual-decoder net (ddunet.py), PointGroup's
test-time input path (network.md section 1) and ScoreNet's per-cluster voxelisation (section 5).
"""

from __future__ import annotations

from collections import OrderedDict
from typing import Dict, List, Optional, Sequence

import numpy as np
import torch
from torch import nn

from .sparse import (SparseConv3d, SparseInverseConv3d, SparseModule, SparseSequential,
                     SparseTensor, SubMConv3d, VoxelInput, voxelize_mean)

BN_EPS = 1e-4          # PointGroup's norm_fn: BatchNorm1d(eps=1e-4, momentum=0.1)
NUM_CLASSES = 20


def batch_norm(c: int) -> nn.BatchNorm1d:
    return nn.BatchNorm1d(c, eps=BN_EPS, momentum=0.1)


class ResidualBlock(SparseModule):
    """Pre-activation: BN-ReLU-SubM3-BN-ReLU-SubM3 plus identity (or a 1x1 conv if Cin != Cout);
    nothing after the sum. Names: i_branch.0 (1x1), conv_branch.{0,3} (BN), conv_branch.{2,5}."""

    def __init__(self, cin: int, cout: int, indice_key: str):
        super().__init__()
        if cin == cout:
            self.i_branch = SparseSequential(nn.Identity())
        else:
            self.i_branch = SparseSequential(SubMConv3d(cin, cout, 1, indice_key))
        self.conv_branch = SparseSequential(
            batch_norm(cin), nn.ReLU(), SubMConv3d(cin, cout, 3, indice_key),
            batch_norm(cout), nn.ReLU(), SubMConv3d(cout, cout, 3, indice_key))

    def forward(self, x: SparseTensor) -> SparseTensor:
        identity = self.i_branch(x)
        out = self.conv_branch(x)
        return out.replace_feature(out.features + identity.features)


def residual_blocks(cins: Sequence[int], cout: int, key: str) -> SparseSequential:
    return SparseSequential(OrderedDict(
        (f"block{i}", ResidualBlock(c, cout, key)) for i, c in enumerate(cins)))


def down(cin: int, cout: int, key: str) -> SparseSequential:
    """`conv`: BN-ReLU-strided conv (indices 0, 2)."""
    return SparseSequential(batch_norm(cin), nn.ReLU(), SparseConv3d(cin, cout, key))


def up(cin: int, cout: int, key: str) -> SparseSequential:
    """`deconv`: BN-ReLU-inverse conv (indices 0, 2) on the paired strided conv's rulebook."""
    return SparseSequential(batch_norm(cin), nn.ReLU(), SparseInverseConv3d(cin, cout, key))


def concat(skip: SparseTensor, upsampled: SparseTensor) -> SparseTensor:
    """Channels [skip, upsampled], skip first (PointGroup's order)."""
    return skip.replace_feature(torch.cat((skip.features, upsampled.features), dim=1))


class UBlock(SparseModule):
    """PointGroup's recursive U-Net level. planes = [C_l, C_l+1, ...]; level = l (1-based) names
    the rulebooks subm{l} and spconv{l}."""

    def __init__(self, planes: Sequence[int], block_reps: int = 2, level: int = 1):
        super().__init__()
        c = planes[0]
        self.blocks = residual_blocks([c] * block_reps, c, f"subm{level}")
        if len(planes) > 1:
            self.conv = down(c, planes[1], f"spconv{level}")
            self.u = UBlock(planes[1:], block_reps, level + 1)
            self.deconv = up(planes[1], c, f"spconv{level}")
            self.blocks_tail = residual_blocks([c * (2 - i) for i in range(block_reps)], c,
                                               f"subm{level}")

    def forward(self, x: SparseTensor) -> SparseTensor:
        skip = self.blocks(x)
        if not hasattr(self, "u"):
            return skip
        coarse = self.u(self.conv(skip))
        return self.blocks_tail(concat(skip, self.deconv(coarse)))


def output_layer(c: int) -> SparseSequential:
    return SparseSequential(batch_norm(c), nn.ReLU())


def add_score_branch(model: nn.Module, m: int, block_reps: int) -> None:
    """ScoreNet: score_unet = UBlock([m, 2m]) -> score_outputlayer (BN, ReLU) -> max over each
    cluster's voxels -> score_linear = Linear(m, 1) -> sigmoid (network.md section 5)."""
    model.score_unet = UBlock([m, 2 * m], block_reps, 1)
    model.score_outputlayer = output_layer(m)
    model.score_linear = nn.Linear(m, 1)


def cluster_voxel_input(features: torch.Tensor, xyz_middle: torch.Tensor,
                        clusters: List[torch.Tensor], scale: float = 50.0, full_scale: int = 14,
                        random_shift: bool = False) -> VoxelInput:
    """ScoreNet's per-cluster voxelisation (network.md section 5), batch index = cluster id.
    random_shift=False is the deterministic u1 = u2 = 0 placement the C++ engine uses."""
    dev = features.device
    ids = torch.cat([torch.full((c.numel(),), i, dtype=torch.long, device=dev)
                     for i, c in enumerate(clusters)])
    idx = torch.cat([c.to(dev).long() for c in clusters])
    n_clusters = len(clusters)
    xyz = xyz_middle[idx].float()
    counts = torch.bincount(ids, minlength=n_clusters).float()
    mean = torch.zeros(n_clusters, 3, device=dev).index_add_(0, ids, xyz) / counts[:, None]
    y = xyz - mean[ids]
    lo = torch.full((n_clusters, 3), float("inf"), device=dev).scatter_reduce_(
        0, ids[:, None].expand(-1, 3), y, reduce="amin")
    hi = torch.full((n_clusters, 3), float("-inf"), device=dev).scatter_reduce_(
        0, ids[:, None].expand(-1, 3), y, reduce="amax")
    s = 1.0 / ((hi - lo) / full_scale).max(dim=1)[0] - 0.01
    s = torch.clamp(s, max=scale)
    lo_s, hi_s = lo * s[:, None], hi * s[:, None]
    extent = hi_s - lo_s
    shift = -lo_s
    if random_shift:
        shift = shift + torch.clamp(full_scale - extent - 0.001, min=0) * torch.rand(3, device=dev) \
            + torch.clamp(full_scale - extent + 0.001, max=0) * torch.rand(3, device=dev)
    g = y * s[ids][:, None] + shift[ids]
    assert bool(((g >= 0) & (g < full_scale)).all()), "cluster does not fit the ScoreNet grid"
    coords = torch.cat([ids[:, None], g.long()], dim=1)
    vin = voxelize_mean(coords, features[idx], (full_scale,) * 3, n_clusters)
    vin.extra["cluster_of_voxel"] = vin.coords[:, 0]
    return vin


def score_clusters(model: nn.Module, features: torch.Tensor, xyz_middle: torch.Tensor,
                   clusters: List[torch.Tensor], random_shift: bool = False) -> torch.Tensor:
    """Sigmoid score of each cluster (list of point-index tensors into the forward input)."""
    if not clusters:
        return features.new_zeros(0)
    vin = cluster_voxel_input(features, xyz_middle, clusters, random_shift=random_shift)
    x = SparseTensor(vin.features, vin.coords, vin.spatial_shape, vin.batch_size)
    x = model.score_outputlayer(model.score_unet(x))
    cid = vin.extra["cluster_of_voxel"]
    c = x.features.shape[1]
    # max over a cluster's points equals the max over its voxels (each voxel is in one cluster)
    pooled = torch.full((len(clusters), c), float("-inf"), device=x.features.device)
    pooled = pooled.scatter_reduce(0, cid[:, None].expand(-1, c), x.features, reduce="amax")
    return torch.sigmoid(model.score_linear(pooled)).squeeze(1)


# ---- PointGroup's test-time input path (network.md section 1) ------------------------------

def centre_points(xyz: np.ndarray) -> np.ndarray:
    """xyz_middle: float32 points minus their mean (mean taken in float64, as the C++ engine)."""
    xyz = np.asarray(xyz, dtype=np.float64)
    return (xyz - xyz.mean(axis=0)).astype(np.float32)


def prepare_batch(scenes: Sequence[Dict[str, np.ndarray]], scale: float = 50.0,
                  full_scale: int = 128, use_coords: bool = True,
                  device: str = "cpu") -> VoxelInput:
    """Voxelises scenes into one batch. Each scene: 'xyz_middle' [N,3] (metres, already centred
    and augmented as the caller wishes) and 'rgb' [N,3] in [-1, 1]. Voxel = floor(scale*xyz -
    per-scene min) in float64; features [r, g, b, x, y, z] (x, y, z = xyz_middle, float32).
    extra['xyz_middle'] [N,3] float32 and extra['batch_offsets'] [B+1] are returned too."""
    locs, feats, xyzs, offsets = [], [], [], [0]
    for b, sc in enumerate(scenes):
        xyz = np.asarray(sc["xyz_middle"], dtype=np.float64)
        v = xyz * scale
        v = (v - v.min(axis=0)).astype(np.int64)
        locs.append(np.concatenate([np.full((len(v), 1), b, np.int64), v], axis=1))
        f = [np.asarray(sc["rgb"], np.float32)]
        if use_coords:
            f.append(xyz.astype(np.float32))
        feats.append(np.concatenate(f, axis=1))
        xyzs.append(xyz.astype(np.float32))
        offsets.append(offsets[-1] + len(v))
    locs = torch.from_numpy(np.concatenate(locs)).to(device)
    shape = np.maximum(locs[:, 1:].max(dim=0)[0].cpu().numpy() + 1, full_scale)
    vin = voxelize_mean(locs, torch.from_numpy(np.concatenate(feats)).to(device),
                        tuple(int(s) for s in shape), len(scenes))
    vin.extra["xyz_middle"] = torch.from_numpy(np.concatenate(xyzs)).to(device)
    vin.extra["batch_offsets"] = torch.tensor(offsets, device=device)
    return vin


def prepare_scene(xyz: np.ndarray, rgb_uint8: np.ndarray, scale: float = 50.0,
                  use_coords: bool = True, device: str = "cpu") -> VoxelInput:
    """The test path the C++ engine implements: centre, colour c/127.5 - 1, no augmentation."""
    rgb = np.asarray(rgb_uint8, np.float32) / 127.5 - 1.0
    return prepare_batch([{"xyz_middle": centre_points(xyz), "rgb": rgb}], scale,
                         use_coords=use_coords, device=device)


# ---- the network ----------------------------------------------------------------------------

class PointGroup(nn.Module):
    """Backbone (input_conv, UBlock of `levels` levels with planes k*m, output_layer), semantic
    head `linear`, offset head `offset` + `offset_linear`, ScoreNet branch."""

    architecture = "pointgroup"

    def __init__(self, m: int = 16, levels: int = 7, in_channels: int = 6,
                 classes: int = NUM_CLASSES, block_reps: int = 2):
        super().__init__()
        self.m, self.levels, self.in_channels, self.classes = m, levels, in_channels, classes
        self.block_reps = block_reps
        self.input_conv = SparseSequential(SubMConv3d(in_channels, m, 3, "subm1"))
        self.unet = UBlock([m * (i + 1) for i in range(levels)], block_reps, 1)
        self.output_layer = output_layer(m)
        self.linear = nn.Linear(m, classes)
        self.offset = nn.Sequential(nn.Linear(m, m), batch_norm(m), nn.ReLU())
        self.offset_linear = nn.Linear(m, 3)
        add_score_branch(self, m, block_reps)

    def hyper_parameters(self) -> Dict[str, str]:
        return {"architecture": self.architecture, "m": str(self.m), "levels": str(self.levels),
                "in_channels": str(self.in_channels), "classes": str(self.classes),
                "block_reps": str(self.block_reps), "score_input": "backbone"}

    def forward(self, vin: VoxelInput) -> Dict[str, torch.Tensor]:
        x = SparseTensor(vin.features, vin.coords, vin.spatial_shape, vin.batch_size)
        x = self.output_layer(self.unet(self.input_conv(x)))
        f = x.features[vin.point_to_voxel]
        return {"semantic_logits": self.linear(f),
                "offsets": self.offset_linear(self.offset(f)),
                "features": f}

    def score(self, features, xyz_middle, clusters, random_shift=False):
        return score_clusters(self, features, xyz_middle, clusters, random_shift)
