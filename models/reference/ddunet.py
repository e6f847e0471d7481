"""HIDA's dual-decoder U-Net ("DD-UNet"): one shared sparse encoder, two decoders (semantic and
offset), PointGroup's heads and ScoreNet. Plain PyTorch, trainable (autograd, CPU or CUDA).

The layer-level design is network.md section 2.4 (HIDA published no code): PointGroup's blocks,
5 levels with planes [m, 2m, 3m, 4m, 5m]; "S" is m = 16, "L" is m = 32.

STATE-DICT NAMES (stable; the C++ engine, the converter and trained checkpoints rely on them).
<lvl> is "unet." followed by "u." (l - 1) times, for level l = 1..levels; <bn> is
{weight, bias, running_mean, running_var, num_batches_tracked}; <res> is a ResidualBlock:
conv_branch.0.<bn>, conv_branch.2.weight [3,3,3,Cin,Cout], conv_branch.3.<bn>,
conv_branch.5.weight [3,3,3,Cout,Cout], and i_branch.0.weight [1,1,1,Cin,Cout] when Cin != Cout.
All sparse-conv weights are spconv 1.x RSCK [k,k,k,Cin,Cout]; Linear weights are [out, in].

  input_conv.0.weight                      [3,3,3,in_channels,m]          SubM3, rulebook subm1
  <lvl>blocks.block{0,1}.<res>             C_l -> C_l                    encoder (shared)
  <lvl>conv.0.<bn>, <lvl>conv.2.weight     [2,2,2,C_l,C_l+1]   (l < L)   BN-ReLU-strided conv
  <lvl>deconv_sem.0.<bn>, .2.weight        [2,2,2,C_l+1,C_l]   (l < L)   semantic decoder
  <lvl>blocks_tail_sem.block0.<res>        2C_l -> C_l (with i_branch)
  <lvl>blocks_tail_sem.block1.<res>        C_l -> C_l
  <lvl>deconv_off.*, <lvl>blocks_tail_off.*  the same for the offset decoder
  output_layer_sem.0.<bn>, output_layer_off.0.<bn>        [m]   each decoder's final BN-ReLU
  linear.{weight [classes,m], bias}                       semantic head on the semantic decoder
  offset.0.{weight [m,m], bias}, offset.1.<bn>             offset head on the offset decoder
  offset_linear.{weight [3,m], bias [3]}
  score_unet.<UBlock([m,2m]) as PointGroup>, score_outputlayer.0.<bn>, score_linear.{weight [1,m], bias}

Concatenation in each decoder is [encoder skip at level l, upsampled], skip first. The deepest
level's `blocks` output feeds both decoders. ScoreNet reads the semantic decoder's point
features by default (score_input="semantic"; "offset" is the alternative).
At m = 16 this is 506 entries and about 4.06 M parameters.
"""

from __future__ import annotations

from typing import Dict, Tuple

import torch
from torch import nn

from .pointgroup import (NUM_CLASSES, add_score_branch, batch_norm, concat, down,
                         output_layer, residual_blocks, score_clusters, up)
from .sparse import SparseModule, SparseSequential, SparseTensor, SubMConv3d, VoxelInput


class DualUBlock(SparseModule):
    """One level of the shared encoder with its two decoders; returns (semantic, offset)."""

    def __init__(self, planes, block_reps: int = 2, level: int = 1):
        super().__init__()
        c = planes[0]
        key = f"subm{level}"
        self.blocks = residual_blocks([c] * block_reps, c, key)
        if len(planes) > 1:
            tail = [c * (2 - i) for i in range(block_reps)]
            self.conv = down(c, planes[1], f"spconv{level}")
            self.u = DualUBlock(planes[1:], block_reps, level + 1)
            self.deconv_sem = up(planes[1], c, f"spconv{level}")
            self.blocks_tail_sem = residual_blocks(tail, c, key)
            self.deconv_off = up(planes[1], c, f"spconv{level}")
            self.blocks_tail_off = residual_blocks(tail, c, key)

    def forward(self, x: SparseTensor) -> Tuple[SparseTensor, SparseTensor]:
        skip = self.blocks(x)
        if not hasattr(self, "u"):
            return skip, skip
        sem, off = self.u(self.conv(skip))
        sem = self.blocks_tail_sem(concat(skip, self.deconv_sem(sem)))
        off = self.blocks_tail_off(concat(skip, self.deconv_off(off)))
        return sem, off


class DDUNet(nn.Module):
    architecture = "ddunet"

    def __init__(self, m: int = 16, levels: int = 5, in_channels: int = 6,
                 classes: int = NUM_CLASSES, block_reps: int = 2, score_input: str = "semantic"):
        super().__init__()
        if score_input not in ("semantic", "offset"):
            raise ValueError("score_input must be 'semantic' or 'offset'")
        self.m, self.levels, self.in_channels, self.classes = m, levels, in_channels, classes
        self.block_reps, self.score_input = block_reps, score_input
        self.input_conv = SparseSequential(SubMConv3d(in_channels, m, 3, "subm1"))
        self.unet = DualUBlock([m * (i + 1) for i in range(levels)], block_reps, 1)
        self.output_layer_sem = output_layer(m)
        self.output_layer_off = output_layer(m)
        self.linear = nn.Linear(m, classes)
        self.offset = nn.Sequential(nn.Linear(m, m), batch_norm(m), nn.ReLU())
        self.offset_linear = nn.Linear(m, 3)
        add_score_branch(self, m, block_reps)

    def hyper_parameters(self) -> Dict[str, str]:
        return {"architecture": self.architecture, "m": str(self.m), "levels": str(self.levels),
                "in_channels": str(self.in_channels), "classes": str(self.classes),
                "block_reps": str(self.block_reps), "score_input": self.score_input}

    def forward(self, vin: VoxelInput) -> Dict[str, torch.Tensor]:
        """Per-point outputs: semantic_logits [N, classes], offsets [N, 3] (metres, point ->
        instance centre), features [N, m] (ScoreNet input), features_sem, features_off."""
        x = SparseTensor(vin.features, vin.coords, vin.spatial_shape, vin.batch_size)
        sem, off = self.unet(self.input_conv(x))
        f_sem = self.output_layer_sem(sem).features[vin.point_to_voxel]
        f_off = self.output_layer_off(off).features[vin.point_to_voxel]
        return {"semantic_logits": self.linear(f_sem),
                "offsets": self.offset_linear(self.offset(f_off)),
                "features": f_sem if self.score_input == "semantic" else f_off,
                "features_sem": f_sem, "features_off": f_off}

    def score(self, features, xyz_middle, clusters, random_shift=False):
        return score_clusters(self, features, xyz_middle, clusters, random_shift)


def ddunet_s(**kw) -> DDUNet:
    return DDUNet(m=16, **kw)


def ddunet_l(**kw) -> DDUNet:
    return DDUNet(m=32, **kw)
