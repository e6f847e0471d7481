"""Cluster proposals for TRAINING ScoreNet (PointGroup's ball-query + same-label BFS, network.md
section 4), vectorised in torch.

Points with semantic prediction > 1 (not wall / floor) are linked when they are closer than
`radius`, have the same predicted class and the same batch index; connected components with at
least `min_points` points are the proposals. `shifted_set` adds, as the engine does, the merged
fragments (src/perception/cluster.cpp, ClusterOptions::merge_centres_m). To stay vectorised on a
CPU, neighbours are found on a grid of cells of edge radius/sqrt(3) (two points in one cell are
always linked); for each point only the first `per_cell` points of each of the 124 surrounding
cells are tested. That can miss a link the engine's exact ball query finds, which only matters for
training ScoreNet: the C++ engine (src/nn) does the exact clustering at inference.
"""

from __future__ import annotations

import math
from typing import List

import torch


def _components(n: int, a: torch.Tensor, b: torch.Tensor) -> torch.Tensor:
    """Connected-component label (smallest member index) of each of n nodes, edges (a, b)."""
    label = torch.arange(n)
    while True:
        m = torch.minimum(label[a], label[b])
        new = label.clone()
        new.scatter_reduce_(0, a, m, reduce="amin")
        new.scatter_reduce_(0, b, m, reduce="amin")
        new = new[new]                                   # pointer jumping
        if torch.equal(new, label):
            return label
        label = new


# PointGroup's radius. The shifted points pile at instance centres whatever the voxel size, so
# it stays for them; the original points use the model's own (convert.cluster_radius_for).
SHIFTED_RADIUS = 0.03


def cluster(xyz: torch.Tensor, sem_pred: torch.Tensor, batch: torch.Tensor,
            radius: float = SHIFTED_RADIUS, min_points: int = 50, per_cell: int = 4,
            chunk: int = 4096) -> List[torch.Tensor]:
    cand = torch.nonzero(sem_pred > 1).squeeze(1)
    if cand.numel() < min_points:
        return []
    p = xyz[cand].detach()
    edge = radius / math.sqrt(3)
    cell = torch.floor((p - p.min(0)[0]) / edge).long() + 2
    dims = cell.max(0)[0] + 3
    lab = sem_pred[cand].long()
    bat = batch[cand].long()
    group = bat * 20 + lab                               # links stay inside (batch, class)

    def key(c, g):
        return ((g * dims[0] + c[:, 0]) * dims[1] + c[:, 1]) * dims[2] + c[:, 2]
    k = key(cell, group)
    sorted_k, order = torch.sort(k)
    n = cand.numel()
    # points sharing a cell are linked: chain them in sorted order
    same = sorted_k[1:] == sorted_k[:-1]
    ea, eb = [order[:-1][same]], [order[1:][same]]
    r = torch.arange(-2, 3)
    offs = torch.stack(torch.meshgrid(r, r, r, indexing="ij"), -1).reshape(-1, 3)
    offs = offs[(offs != 0).any(1)]
    for s in range(0, n, chunk):
        rows = torch.arange(s, min(n, s + chunk))
        qk = key((cell[rows][:, None, :] + offs[None]).reshape(-1, 3),
                 group[rows].repeat_interleave(len(offs)))
        lo = torch.searchsorted(sorted_k, qk)
        src = rows.repeat_interleave(len(offs))
        for j in range(per_cell):
            pos = (lo + j).clamp(max=n - 1)
            hit = sorted_k[pos] == qk
            dst = order[pos]
            d2 = (p[src] - p[dst]).square().sum(1)
            ok = hit & (d2 < radius * radius)
            ea.append(src[ok])
            eb.append(dst[ok])
    comp = _components(n, torch.cat(ea), torch.cat(eb))
    uniq, inv, counts = torch.unique(comp, return_inverse=True, return_counts=True)
    out = []
    big = torch.nonzero(counts >= min_points).squeeze(1)
    if big.numel() == 0:
        return []
    sorted_inv, order = torch.sort(inv, stable=True)
    starts = torch.cumsum(counts, 0) - counts
    for c in big.tolist():
        out.append(cand[order[starts[c]:starts[c] + counts[c]]])
    return out


# ClusterOptions::merge_centres_m (include/hida/perception/perception.hpp)
MERGE_CENTRES = 0.05


def merged_fragments(props: List[torch.Tensor], shifted: torch.Tensor, sem_pred: torch.Tensor,
                     batch: torch.Tensor, centre_distance: float = MERGE_CENTRES) -> List[torch.Tensor]:
    """Groups of two or more proposals of one batch item whose centres (means of their shifted
    points) chain within `centre_distance`, each one proposal with a point of its majority class
    (ties: the lower class index) first, where a proposal's class is read."""
    if len(props) < 2:
        return []
    centre = torch.stack([shifted[p].mean(0) for p in props])
    item = torch.stack([batch[p[0]] for p in props])
    near = (torch.cdist(centre, centre) < centre_distance) & (item[:, None] == item[None, :])
    a, b = torch.nonzero(near, as_tuple=True)
    group = _components(len(props), a, b)
    out = []
    for g in torch.unique(group).tolist():
        members = torch.nonzero(group == g).squeeze(1).tolist()
        if len(members) < 2:
            continue
        p = torch.cat([props[k] for k in members])
        winner = int(torch.bincount(sem_pred[p], minlength=20).argmax())  # first maximum
        first = int(torch.nonzero(sem_pred[p] == winner)[0])
        p[0], p[first] = p[first].clone(), p[0].clone()
        out.append(p)
    return out


def shifted_set(shifted: torch.Tensor, sem_pred: torch.Tensor, batch: torch.Tensor,
                radius: float = SHIFTED_RADIUS) -> List[torch.Tensor]:
    """The engine's proposals from the shifted points: per class, then the merged fragments."""
    props = cluster(shifted, sem_pred, batch, radius)
    return props + merged_fragments(props, shifted, sem_pred, batch)
