"""The Dynamic Graph Transformer (paper eqs. 4-10): cross-modal graph encoder of DGNav.

Each layer l updates graph tokens V (B, N, D) with instruction words W (B, L, D):

    E  = E_geo + omega_1^l E_sem(V) + omega_2^l E_inst(V, W_L)              (eqs. 4-7)
    V <- LN(V + CrossAttn(V, W))                                            (text grounding)
    V <- LN(V + GASA(V, E)),  GASA = softmax(Q K^T / sqrt(d_k) + E + M) V    (eqs. 8, 10)
    V <- LN(V + FFN(V))                                                     (eq. 9)

The residual updates are post-norm, as ETPNav's layers are (the paper's eq. 9 writes the FFN's
LN before it), and a cross-attention to the words precedes GASA in each layer (the paper's
equations leave it out; ETPNav's cross-modal encoder has it).

E is computed from the layer's input tokens (as the reference code does) and shared by all
heads. M is 0 for real tokens and -inf for padding keys, so padding never receives attention.
E_geo is computed once from the distance matrix and shared by the
layers; E_sem / E_inst have their own MLPs and omegas per layer
(:class:`~dgnav.model.edge_fusion.DynamicEdgeFusion`).

Training strategies (Table VI): node gating V <- V * (1 + sigmoid(MLP(V))) on the input
tokens, with the MLP's last layer initialised so the gate starts near 0 (identity); geometric
dropout zeroes E_geo with probability ``geo_dropout_p`` per training forward; annealing raises
that probability over training (:func:`annealed_geo_dropout`). The gate acts in eval mode too;
dropout and annealing do not.
"""

from __future__ import annotations

import math

import torch
from torch import nn

from dgnav.model.edge_fusion import DynamicEdgeFusion, GeometricEdge


def annealed_geo_dropout(step: int, total_steps: int, p_max: float) -> float:
    """Geometric annealing: the dropout probability rises linearly from 0 at step 0 to ``p_max`` at
    ``total_steps``; a schedule of no steps (one epoch) is at its end, ``p_max``."""
    if total_steps <= 0:
        return p_max
    return p_max * min(max(step, 0) / total_steps, 1.0)


class GraphAwareSelfAttention(nn.Module):
    """Multi-head self-attention with an additive pairwise bias (eq. 10)."""

    def __init__(self, hidden: int, heads: int, dropout: float = 0.1):
        super().__init__()
        if hidden % heads:
            raise ValueError(f"hidden {hidden} must divide by heads {heads}")
        self.heads, self.d_k = heads, hidden // heads
        self.qkv = nn.Linear(hidden, 3 * hidden)
        self.out = nn.Linear(hidden, hidden)
        self.dropout = nn.Dropout(dropout)

    def forward(self, x: torch.Tensor, bias: torch.Tensor, valid: torch.Tensor):
        """x (B, N, D), bias (B, N, N), valid (B, N) bool -> (B, N, D), attention (B, H, N, N)."""
        b, n, d = x.shape
        q, k, v = self.qkv(x).reshape(b, n, 3, self.heads, self.d_k).permute(2, 0, 3, 1, 4)  # 3 x (B, H, N, d_k)
        scores = q @ k.transpose(-1, -2) / math.sqrt(self.d_k) + bias[:, None]  # (B, H, N, N)
        scores = scores.masked_fill(~valid[:, None, None, :], float("-inf"))
        attn = torch.softmax(scores, dim=-1)
        out = (self.dropout(attn) @ v).transpose(1, 2).reshape(b, n, d)  # (B, N, H * d_k)
        return self.out(out), attn


class DGTLayer(nn.Module):
    def __init__(self, hidden: int, heads: int, dropout: float, use_esem: bool, use_einst: bool, omega_init: float,
                 esem_hidden: int | None = None):
        super().__init__()
        self.cross = nn.MultiheadAttention(hidden, heads, dropout=dropout, batch_first=True)
        self.fusion = DynamicEdgeFusion(hidden, use_esem=use_esem, use_einst=use_einst, omega_init=omega_init,
                                        esem_hidden=esem_hidden)
        self.gasa = GraphAwareSelfAttention(hidden, heads, dropout)
        self.ffn = nn.Sequential(nn.Linear(hidden, 4 * hidden), nn.GELU(), nn.Linear(4 * hidden, hidden))
        self.norm1, self.norm2, self.norm3 = nn.LayerNorm(hidden), nn.LayerNorm(hidden), nn.LayerNorm(hidden)
        self.drop = nn.Dropout(dropout)

    def forward(self, v, words, word_valid, pooled_text, e_geo, valid):
        e, terms = self.fusion(v, pooled_text, e_geo)  # from the layer input, as the reference code does
        c, _ = self.cross(v, words, words, key_padding_mask=~word_valid, need_weights=False)
        v = self.norm1(v + self.drop(c))
        a, attn = self.gasa(v, e, valid)
        v = self.norm2(v + self.drop(a))
        v = self.norm3(v + self.drop(self.ffn(v)))
        return v, attn, terms


class NodeGate(nn.Module):
    """V <- V * (1 + sigmoid(MLP(V))), starting at sigmoid(-8) ~ 3e-4 (near identity)."""

    def __init__(self, hidden: int, init_bias: float = -8.0):
        super().__init__()
        self.mlp = nn.Sequential(nn.Linear(hidden, hidden // 2), nn.ReLU(), nn.Linear(hidden // 2, hidden))
        nn.init.zeros_(self.mlp[-1].weight)
        nn.init.constant_(self.mlp[-1].bias, init_bias)

    def value(self, v: torch.Tensor) -> torch.Tensor:
        """The gate sigmoid(MLP(V)) (B, N, D) of tokens V (B, N, D)."""
        return torch.sigmoid(self.mlp(v))

    def forward(self, v: torch.Tensor) -> torch.Tensor:
        return v * (1 + self.value(v))


class DynamicGraphTransformer(nn.Module):
    """A stack of :class:`DGTLayer` with the shared E_geo, node gating and geometric dropout."""

    def __init__(self, hidden: int, heads: int, layers: int, dropout: float = 0.1, use_esem: bool = True,
                 use_einst: bool = True, omega_init: float = 0.1, node_gating: bool = False,
                 geo_dropout_p: float = 0.0, esem_hidden: int | None = None):
        super().__init__()
        self.geo = GeometricEdge()
        self.layers = nn.ModuleList(DGTLayer(hidden, heads, dropout, use_esem=use_esem, use_einst=use_einst,
                                             omega_init=omega_init, esem_hidden=esem_hidden) for _ in range(layers))
        self.gate = NodeGate(hidden) if node_gating else None
        self.geo_dropout_p = geo_dropout_p

    def omegas(self) -> list[nn.Parameter]:
        """The per-layer omegas (their own parameter group, docs/design.md 2.2)."""
        return [layer.fusion.omega for layer in self.layers]

    def omega_values(self) -> dict[str, float]:
        """Every layer's omegas of the terms in use, as ``omega_<term>_l<layer>`` (logged each epoch)."""
        return {f"omega_{name}_l{i}": float(layer.fusion.omega[k].detach())
                for i, layer in enumerate(self.layers) for k, name in layer.fusion.active_terms()}

    def forward(self, v, valid, dist_m, words, word_valid, pooled_text, return_maps: bool = False):
        """v (B, N, D), valid (B, N), dist_m (B, N, N), words (B, L, D), word_valid (B, L), pooled (B, D)."""
        if self.gate is not None:
            v = self.gate(v)
        e_geo = self.geo(dist_m)
        if self.training and self.geo_dropout_p > 0 and torch.rand(()) < self.geo_dropout_p:
            e_geo = torch.zeros_like(e_geo)
        maps = []
        for layer in self.layers:
            v, attn, terms = layer(v, words, word_valid, pooled_text, e_geo, valid)
            if return_maps:
                maps.append({"attention": attn.detach(), **{k: t.detach() for k, t in terms.items()}})
        return v, maps
