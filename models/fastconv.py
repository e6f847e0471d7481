"""Faster sparse convolutions for TRAINING the reference networks on a CPU.

models/reference/sparse.py computes a conv as one small matmul + index_add per kernel offset
(27 for SubM3), which on a CPU spends most of its time copying. Here every conv is one
"gather-GEMM": a per-output-row table of input rows (one column per kernel offset, the input
count where there is no input) gathers the inputs into [M, K*Cin] and a single matmul with the
RSCK weight viewed as [K*Cin, Cout] gives the output. A custom autograd Function recomputes the gather in
backward instead of storing the [M, K*Cin] matrix, so memory stays O(M*Cin), and gets the input
gradient from the transposed rulebook by another gather-GEMM (no scatter-add). A whole-room
step (fwd + bwd, 28 865 voxels, one core) went from 3.6-4.5 s to 2.5-2.9 s; the gradients equal
the reference's in float64 (tests/nn/check_training_convs.py).

The weights, state-dict names and the math are the reference's (same rulebooks: same sites,
same boundary drop); only the summation order differs (float32 rounding). `enable()` swaps the
forward methods of the reference classes; `differences()` compares both paths.
"""

from __future__ import annotations

import ctypes

import torch

from models.reference import sparse as ref

_ORIGINAL = {}


def _gather(features: torch.Tensor, table: torch.Tensor) -> torch.Tensor:
    """[M, K*C]: row o holds features[table[o, k]] for each k, zeros where table[o, k] is
    len(features) (no input there). index_select into a buffer of our own: PyTorch 1.13's
    allocating index_select took 120 ms for 540 000 rows of 16 floats, into `out=` 2.5 ms
    (measured on the 2-core VM, one thread, with _keep_freed_memory())."""
    padded = torch.cat([features, features.new_zeros(1, features.shape[1])])
    idx = table.reshape(-1)
    out = features.new_empty(idx.shape[0], features.shape[1])
    return torch.index_select(padded, 0, idx, out=out).reshape(table.shape[0], -1)


def _keep_freed_memory() -> None:
    """glibc hands blocks over 128 KB back to the kernel when they are freed, so every gather
    buffer (tens of MB) is page-faulted in again, 4 KB at a time: on this VM that cost 130 ms
    per buffer, more than the GEMM it feeds. Raising the mmap and trim thresholds keeps freed
    memory in the heap for the next buffer (what MALLOC_MMAP_THRESHOLD_ etc. would do, set
    from inside so that every way of starting training gets it)."""
    try:
        libc = ctypes.CDLL("libc.so.6")
    except OSError:
        return                                            # not glibc: leave the allocator be
    m_trim_threshold, m_top_pad, m_mmap_threshold = -1, -2, -3
    libc.mallopt(m_mmap_threshold, 1 << 30)
    libc.mallopt(m_trim_threshold, (1 << 31) - 1)
    libc.mallopt(m_top_pad, 256 << 20)


class _GatherGemm(torch.autograd.Function):
    """out[o] = sum_k features[table[o, k]] @ W[k] (table len(features): no contribution).

    `transposed` is the same rulebook seen from the inputs: transposed[i, k'] = o wherever
    table[o, k] = i, with k' = k, or k' = K-1-k when `flip` (a submanifold conv's centred
    offsets, where offset K-1-k is minus offset k). The input gradient is then one more
    gather-GEMM of the output gradient instead of a scatter-add, which on a CPU costs several
    times more than a gather."""

    @staticmethod
    def forward(ctx, features, weight, table, transposed, flip):
        k, cin, cout = weight.shape
        out = _gather(features, table) @ weight.reshape(k * cin, cout)
        ctx.save_for_backward(features, weight, table, transposed)
        ctx.flip = flip
        return out

    @staticmethod
    def backward(ctx, grad_out):
        features, weight, table, transposed = ctx.saved_tensors
        k, cin, cout = weight.shape
        grad_features = grad_weight = None
        if ctx.needs_input_grad[1]:
            grad_weight = (_gather(features, table).t() @ grad_out).reshape(k, cin, cout)
        if ctx.needs_input_grad[0]:
            w = weight.flip(0) if ctx.flip else weight
            grad_features = _gather(grad_out, transposed) @ w.transpose(1, 2).reshape(k * cout, cin)
        return grad_features, grad_weight, None, None, None


def _subm_table(x: ref.SparseTensor, key: str) -> torch.Tensor:
    name = key + "#table"
    table = x.rulebooks.get(name)
    if table is None:
        index = ref.CoordinateIndex(x.coords, x.spatial_shape)
        cols = []
        for d in ref.kernel_offsets(3, True, x.coords.device):
            q = x.coords.clone()
            q[:, 1:] += d
            cols.append(index.lookup(q))
        table = torch.stack(cols, dim=1)
        table[table < 0] = x.coords.shape[0]
        x.rulebooks[name] = table
    return table


def _strided_tables(x: ref.SparseTensor, key: str):
    """(down table [Mc, 8] of fine rows, up table [Mf, 8] of coarse rows) for the pair `key`."""
    book = ref.strided_rulebook(x, key)
    name = key + "#tables"
    tables = x.rulebooks.get(name)
    if tables is None:
        mc, mf = book.coarse_coords.shape[0], book.fine_coords.shape[0]
        down = torch.full((mc, 8), mf, dtype=torch.long, device=x.coords.device)
        up = torch.full((mf, 8), mc, dtype=torch.long, device=x.coords.device)
        for k, (fine, coarse) in enumerate(book.pairs):
            down[coarse, k] = fine
            up[fine, k] = coarse
        tables = (down, up)
        x.rulebooks[name] = tables
    return book, tables


def _subm_forward(self, x):
    w = self.weight.reshape(-1, self.weight.shape[-2], self.weight.shape[-1])
    if self.kernel_size == 1:
        return x.replace_feature(x.features @ w[0])
    table = _subm_table(x, self.indice_key)
    return x.replace_feature(_GatherGemm.apply(x.features, w, table, table, True))


def _down_forward(self, x):
    book, (down, up) = _strided_tables(x, self.indice_key)
    w = self.weight.reshape(8, self.weight.shape[-2], self.weight.shape[-1])
    out = _GatherGemm.apply(x.features, w, down, up, False)
    return ref.SparseTensor(out, book.coarse_coords, book.coarse_shape, x.batch_size, x.rulebooks)


def _up_forward(self, x):
    book = x.rulebooks[self.indice_key]
    down, up = x.rulebooks[self.indice_key + "#tables"]   # built by the paired strided conv
    w = self.weight.reshape(8, self.weight.shape[-2], self.weight.shape[-1])
    out = _GatherGemm.apply(x.features, w, up, down, False)
    return ref.SparseTensor(out, book.fine_coords, book.fine_shape, x.batch_size, x.rulebooks)


def enable() -> None:
    """Route SubMConv3d / SparseConv3d / SparseInverseConv3d through the gather-GEMM path."""
    if _ORIGINAL:
        return
    _keep_freed_memory()
    for cls, fwd in ((ref.SubMConv3d, _subm_forward), (ref.SparseConv3d, _down_forward),
                     (ref.SparseInverseConv3d, _up_forward)):
        _ORIGINAL[cls] = cls.forward
        cls.forward = fwd


def disable() -> None:
    for cls, fwd in _ORIGINAL.items():
        cls.forward = fwd
    _ORIGINAL.clear()


def differences(model, vin) -> dict:
    """Relative difference (max |a - b| / max |a|) between the reference path (a) and the
    gather-GEMM path (b) of each output head and of each parameter's gradient of a loss on
    both heads. Gradients that are exactly zero (a bias followed by BatchNorm: only their
    rounding would show) are left out. The enable()/disable() state is restored."""
    def run():
        model.zero_grad()
        out = model(vin)
        (out["semantic_logits"].square().mean() + out["offsets"].square().mean()).backward()
        tensors = {"semantic_logits": out["semantic_logits"].detach(),
                   "offsets": out["offsets"].detach()}
        tensors.update({"gradient of " + n: p.grad.clone()
                        for n, p in model.named_parameters() if p.grad is not None})
        return tensors
    was = bool(_ORIGINAL)
    disable()
    a = run()
    enable()
    b = run()
    if not was:
        disable()
    if a.keys() != b.keys():
        raise ValueError("the two paths gave gradients to different parameters")
    scale = max(float(t.abs().max()) for n, t in a.items() if n.startswith("gradient"))
    return {n: float((t - b[n]).abs().max() / t.abs().max()) for n, t in a.items()
            if not n.startswith("gradient") or t.abs().max() >= 1e-12 * scale}
