"""Sparse 3-D convolution in plain PyTorch: the reference for HIDA's C++ engine.

Everything here is ordinary torch (sorting, searchsorted, gather, matmul, index_add), so it runs
on CPU or CUDA, supports autograd (it is usable for training), and is independent of the C++
engine's hash tables and micro-kernels.

Conventions follow spconv 1.x exactly (see docs/network.md, sections 2 and 6):

* A sparse tensor has int64 coordinates [M, 4] = (batch, x, y, z), features [M, C], a spatial
  shape (Sx, Sy, Sz) and a batch size.
* Weights are RSCK: [k, k, k, Cin, Cout], row-major, the kernel axes following the x, y, z index
  columns. Flattened, the kernel offset is K = k0*k*k + k1*k + k2 (z fastest).
* Submanifold 3x3x3 (pad 1): output o takes input o + (dx, dy, dz) through W[dx+1, dy+1, dz+1]
  (cross-correlation, not a flipped convolution); outputs are exactly the input sites.
* Strided 2x2x2 (stride 2, pad 0): output o = floor(p / 2) takes p = 2o + (a, b, c) through
  W[a, b, c]. The output shape is floor(S / 2); an input whose parent is outside it (the last
  plane when S is odd) has no parent ("boundary drop", as spconv's getValidOutPos).
* Inverse 2x2x2: reuses the paired strided conv's rulebook in reverse; writes exactly the fine
  site list, in its row order; sites without a parent get 0.
* Rulebooks are cached per `indice_key` on the tensor (shared by every conv of a level, and by
  derived tensors), like spconv's indice_dict.
* Convs carry no bias (PointGroup builds them all with bias=False).
"""

from __future__ import annotations

import math
import warnings
from dataclasses import dataclass, field
from typing import Dict, List, Optional, Sequence, Tuple

import torch
from torch import nn

warnings.filterwarnings("ignore", message="scatter_reduce\(\) is in beta")


@dataclass
class SubmRulebook:
    # pairs[K] = (input rows, output rows) for kernel offset K (27 entries, centre K = 13)
    pairs: List[Tuple[torch.Tensor, torch.Tensor]]


@dataclass
class StridedRulebook:
    fine_coords: torch.Tensor          # [Mf, 4]
    fine_shape: Tuple[int, int, int]
    coarse_coords: torch.Tensor        # [Mc, 4]
    coarse_shape: Tuple[int, int, int]
    # pairs[K] = (fine rows, coarse rows) for K = 4a + 2b + c
    pairs: List[Tuple[torch.Tensor, torch.Tensor]]


class SparseTensor:
    """Features on integer voxel sites; shares its rulebook cache with tensors derived from it."""

    def __init__(self, features: torch.Tensor, coords: torch.Tensor,
                 spatial_shape: Sequence[int], batch_size: int,
                 rulebooks: Optional[Dict[str, object]] = None):
        assert coords.dim() == 2 and coords.shape[1] == 4, "coords must be [M, 4] (b, x, y, z)"
        assert features.shape[0] == coords.shape[0], "one feature row per site"
        self.features = features
        self.coords = coords.long()
        self.spatial_shape = tuple(int(s) for s in spatial_shape)
        self.batch_size = int(batch_size)
        self.rulebooks = {} if rulebooks is None else rulebooks

    def replace_feature(self, features: torch.Tensor) -> "SparseTensor":
        return SparseTensor(features, self.coords, self.spatial_shape, self.batch_size,
                            self.rulebooks)


def pack_keys(coords: torch.Tensor, shape: Sequence[int]) -> torch.Tensor:
    """Unique int64 key per (b, x, y, z) with x, y, z in [-1, S]; neighbours just outside the
    grid therefore get keys that match no site."""
    sx, sy, sz = (int(s) + 2 for s in shape)
    b, x, y, z = coords.unbind(1)
    return ((b * sx + (x + 1)) * sy + (y + 1)) * sz + (z + 1)


class CoordinateIndex:
    """Sorted-key lookup: row of each query coordinate, or -1 where no site exists."""

    def __init__(self, coords: torch.Tensor, shape: Sequence[int]):
        self.shape = shape
        keys = pack_keys(coords, shape)
        self.sorted_keys, self.order = torch.sort(keys)

    def lookup(self, query: torch.Tensor) -> torch.Tensor:
        q = pack_keys(query, self.shape)
        pos = torch.searchsorted(self.sorted_keys, q).clamp_(max=self.sorted_keys.numel() - 1)
        found = self.sorted_keys[pos] == q
        rows = self.order[pos]
        return torch.where(found, rows, torch.full_like(rows, -1))


def kernel_offsets(k: int, centred: bool, device=None) -> torch.Tensor:
    """[k^3, 3] offsets in K order (z fastest); centred means k0 - (k-1)/2 (SubM)."""
    r = torch.arange(k, device=device)
    g = torch.stack(torch.meshgrid(r, r, r, indexing="ij"), dim=-1).reshape(-1, 3)
    return g - (k - 1) // 2 if centred else g


def subm_rulebook(x: SparseTensor, key: str) -> SubmRulebook:
    book = x.rulebooks.get(key)
    if book is not None:
        return book
    index = CoordinateIndex(x.coords, x.spatial_shape)
    rows = torch.arange(x.coords.shape[0], device=x.coords.device)
    pairs = []
    for d in kernel_offsets(3, True, x.coords.device):
        q = x.coords.clone()
        q[:, 1:] += d
        src = index.lookup(q)
        ok = src >= 0
        pairs.append((src[ok], rows[ok]))
    book = SubmRulebook(pairs)
    x.rulebooks[key] = book
    return book


def strided_rulebook(x: SparseTensor, key: str) -> StridedRulebook:
    book = x.rulebooks.get(key)
    if book is not None:
        assert isinstance(book, StridedRulebook)
        return book
    coarse_shape = tuple(s // 2 for s in x.spatial_shape)  # (S - 2) div 2 + 1
    parent = x.coords.clone()
    parent[:, 1:] = torch.div(parent[:, 1:], 2, rounding_mode="floor")
    limit = torch.tensor(coarse_shape, device=parent.device)
    valid = (parent[:, 1:] < limit).all(dim=1)            # boundary drop
    fine_rows = torch.nonzero(valid).squeeze(1)
    parent = parent[valid]
    coarse_coords, coarse_of = torch.unique(parent, dim=0, return_inverse=True)
    child = x.coords[valid][:, 1:] - 2 * parent[:, 1:]    # (a, b, c) in {0, 1}
    k_of = child[:, 0] * 4 + child[:, 1] * 2 + child[:, 2]
    pairs = []
    for k in range(8):
        sel = k_of == k
        pairs.append((fine_rows[sel], coarse_of[sel]))
    book = StridedRulebook(x.coords, x.spatial_shape, coarse_coords, coarse_shape, pairs)
    x.rulebooks[key] = book
    return book


def _accumulate(out: torch.Tensor, rows: torch.Tensor, values: torch.Tensor) -> torch.Tensor:
    # in-place when no gradient is needed (fast path, used by the speed baseline)
    if torch.is_grad_enabled() and (out.requires_grad or values.requires_grad):
        return out.index_add(0, rows, values)
    return out.index_add_(0, rows, values)


def _init_rsck(weight: torch.Tensor) -> None:
    # PyTorch's default conv init (kaiming_uniform a=sqrt(5)): bound = 1/sqrt(fan_in)
    fan_in = weight.shape[-2] * math.prod(weight.shape[:-2])
    nn.init.uniform_(weight, -1.0 / math.sqrt(fan_in), 1.0 / math.sqrt(fan_in))


class SparseModule(nn.Module):
    """Marker: consumes and returns a SparseTensor (plain modules act on its features)."""


class SubMConv3d(SparseModule):
    """Submanifold conv, kernel 3 (pad 1) or 1 (a plain per-site matmul); weight [k,k,k,Cin,Cout]."""

    def __init__(self, cin: int, cout: int, kernel_size: int = 3, indice_key: str = "subm1"):
        super().__init__()
        assert kernel_size in (1, 3)
        self.kernel_size = kernel_size
        self.indice_key = indice_key
        k = kernel_size
        self.weight = nn.Parameter(torch.empty(k, k, k, cin, cout))
        _init_rsck(self.weight)

    def forward(self, x: SparseTensor) -> SparseTensor:
        w = self.weight.reshape(-1, self.weight.shape[-2], self.weight.shape[-1])
        if self.kernel_size == 1:
            return x.replace_feature(x.features @ w[0])
        book = subm_rulebook(x, self.indice_key)
        out = x.features @ w[13]                              # centre: every site, no gather
        for k, (src, dst) in enumerate(book.pairs):
            if k == 13 or src.numel() == 0:
                continue
            out = _accumulate(out, dst, x.features[src] @ w[k])
        return x.replace_feature(out)


class SparseConv3d(SparseModule):
    """Strided conv, kernel 2 stride 2 pad 0; weight [2,2,2,Cin,Cout]."""

    def __init__(self, cin: int, cout: int, indice_key: str):
        super().__init__()
        self.indice_key = indice_key
        self.weight = nn.Parameter(torch.empty(2, 2, 2, cin, cout))
        _init_rsck(self.weight)

    def forward(self, x: SparseTensor) -> SparseTensor:
        book = strided_rulebook(x, self.indice_key)
        w = self.weight.reshape(8, self.weight.shape[-2], self.weight.shape[-1])
        out = x.features.new_zeros(book.coarse_coords.shape[0], w.shape[-1])
        for k, (fine, coarse) in enumerate(book.pairs):
            if fine.numel():
                out = _accumulate(out, coarse, x.features[fine] @ w[k])
        return SparseTensor(out, book.coarse_coords, book.coarse_shape, x.batch_size, x.rulebooks)


class SparseInverseConv3d(SparseModule):
    """Inverse of the strided conv with the same indice_key; weight [2,2,2,Ccoarse,Cfine]."""

    def __init__(self, cin: int, cout: int, indice_key: str):
        super().__init__()
        self.indice_key = indice_key
        self.weight = nn.Parameter(torch.empty(2, 2, 2, cin, cout))
        _init_rsck(self.weight)

    def forward(self, x: SparseTensor) -> SparseTensor:
        book = x.rulebooks[self.indice_key]
        assert isinstance(book, StridedRulebook), f"{self.indice_key} is not a strided rulebook"
        w = self.weight.reshape(8, self.weight.shape[-2], self.weight.shape[-1])
        out = x.features.new_zeros(book.fine_coords.shape[0], w.shape[-1])
        for k, (fine, coarse) in enumerate(book.pairs):
            if fine.numel():
                out = _accumulate(out, fine, x.features[coarse] @ w[k])
        return SparseTensor(out, book.fine_coords, book.fine_shape, x.batch_size, x.rulebooks)


class SparseSequential(nn.Sequential):
    """nn.Sequential whose plain modules (BatchNorm1d, ReLU, Identity) act on the features."""

    def forward(self, x):
        for module in self:
            if isinstance(module, (SparseModule, SparseSequential)):
                x = module(x)
            else:
                x = x.replace_feature(module(x.features))
        return x


# ---- points <-> voxels ---------------------------------------------------------------------

@dataclass
class VoxelInput:
    """A voxelised batch: what the backbone consumes, and how to map voxels back to points."""
    coords: torch.Tensor               # [M, 4] int64 (b, x, y, z)
    features: torch.Tensor             # [M, C] float32, mean of the points' features
    point_to_voxel: torch.Tensor       # [N] int64, voxel row of every point
    spatial_shape: Tuple[int, int, int]
    batch_size: int
    extra: Dict[str, torch.Tensor] = field(default_factory=dict)


def voxelize_mean(point_coords: torch.Tensor, point_features: torch.Tensor,
                  spatial_shape: Sequence[int], batch_size: int) -> VoxelInput:
    """Voxels keyed by (b, x, y, z), numbered in order of their first point (as PointGroup's
    CPU voxelize); a voxel's feature is the mean of its points' features."""
    keys = pack_keys(point_coords, spatial_shape)
    uniq, inverse = torch.unique(keys, return_inverse=True)
    n = keys.numel()
    first = torch.full((uniq.numel(),), n, dtype=torch.long, device=keys.device)
    first.scatter_reduce_(0, inverse, torch.arange(n, device=keys.device), reduce="amin")
    order = torch.argsort(first)                       # sorted-key slot -> first-appearance rank
    rank = torch.empty_like(order)
    rank[order] = torch.arange(order.numel(), device=order.device)
    p2v = rank[inverse]
    m = uniq.numel()
    count = torch.zeros(m, dtype=point_features.dtype, device=keys.device)
    count.index_add_(0, p2v, torch.ones_like(p2v, dtype=point_features.dtype))
    feats = point_features.new_zeros(m, point_features.shape[1])
    feats.index_add_(0, p2v, point_features)
    feats = feats / count[:, None]
    coords = point_coords[first[order]]
    return VoxelInput(coords, feats, p2v, tuple(int(s) for s in spatial_shape), batch_size)
