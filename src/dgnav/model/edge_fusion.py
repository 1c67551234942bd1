"""Dynamic edge fusion: the attention bias of the Dynamic Graph Transformer (paper eqs. 4-7).

For graph tokens v (B, N, D), the instruction's pooled feature W_L (B, D) and pairwise path
distances dist (B, N, N) in metres:

* E_geo(i, j)  = a * dist(i, j) / 30 + b, one learned scalar affine map shared by all
  layers (ETPNav's ``Linear(1, 1)``; the sign is learned; the paper gives it no number)
* E_sem(i, j)  = tanh(MLP([v_i ; v_j])), MLP 2D -> H -> H/2 -> 1 with ReLU               (eq. 4)
  (H = PlannerConfig.esem_hidden; the paper's D, 64 in the CPU preset)
* w_i          = tanh(MLP([v_i ; W_L])),  E_inst(i, j) = w_i * w_j               (eqs. 5, 6)
* E_dynamic    = E_geo + omega_1 * E_sem + omega_2 * E_inst, omega learnable per layer  (eq. 7)

The first layer of the E_sem MLP acts on a concatenation, so it is split into two D -> H maps
applied to v_i and v_j separately and summed: the same function without materialising the
(B, N, N, 2D) input.
"""

from __future__ import annotations

import torch
from torch import nn

DIST_SCALE_M = 30.0


class GeometricEdge(nn.Module):
    """E_geo = Linear(1, 1)(dist / 30), elementwise (the geometric stream before eq. 4)."""

    def __init__(self):
        super().__init__()
        self.affine = nn.Linear(1, 1)

    def forward(self, dist_m: torch.Tensor) -> torch.Tensor:
        return self.affine((dist_m / DIST_SCALE_M).unsqueeze(-1)).squeeze(-1)  # (B, N, N)


class SemanticEdge(nn.Module):
    """E_sem(i, j) = tanh(MLP([v_i ; v_j])) (eq. 4), MLP 2D -> H -> H/2 -> 1 with H = D in the
    paper; ``mlp_hidden`` < D makes the N^2 pairwise part cheaper (its cost is N^2 H^2 / 2)."""

    def __init__(self, hidden: int, mlp_hidden: int | None = None):
        super().__init__()
        h = mlp_hidden or hidden
        self.left = nn.Linear(hidden, h)
        self.right = nn.Linear(hidden, h, bias=False)
        self.rest = nn.Sequential(nn.ReLU(), nn.Linear(h, h // 2), nn.ReLU(), nn.Linear(h // 2, 1))

    def forward(self, v: torch.Tensor) -> torch.Tensor:
        h = self.left(v)[:, :, None, :] + self.right(v)[:, None, :, :]  # (B, N, N, H) = W [v_i ; v_j] + b
        return torch.tanh(self.rest(h).squeeze(-1))  # (B, N, N)


class InstructionEdge(nn.Module):
    """E_inst(i, j) = w_i w_j (eq. 6) with w_i = tanh(MLP([v_i ; W_L])) (eq. 5)."""

    def __init__(self, hidden: int):
        super().__init__()
        self.mlp = nn.Sequential(nn.Linear(2 * hidden, hidden), nn.ReLU(), nn.Linear(hidden, 1))

    def relevance(self, v: torch.Tensor, pooled_text: torch.Tensor) -> torch.Tensor:
        t = pooled_text[:, None, :].expand(-1, v.shape[1], -1)
        return torch.tanh(self.mlp(torch.cat([v, t], dim=-1)).squeeze(-1))  # (B, N)

    def forward(self, v: torch.Tensor, pooled_text: torch.Tensor) -> torch.Tensor:
        w = self.relevance(v, pooled_text)
        return w[:, :, None] * w[:, None, :]  # (B, N, N)


class DynamicEdgeFusion(nn.Module):
    """Per-layer E_dynamic = E_geo + omega_1 E_sem + omega_2 E_inst (eq. 7).

    ``use_esem`` / ``use_einst`` switch the terms (both off: ETPNav's geometric bias only).
    ``forward`` returns E_dynamic and a dict of the three terms and E_dynamic as "E" (for figures).
    """

    TERMS = ("sem", "inst")  # omega[k] weighs E_<TERMS[k]> (eq. 7's omega_1, omega_2)

    def __init__(self, hidden: int, use_esem: bool = True, use_einst: bool = True, omega_init: float = 0.1,
                 esem_hidden: int | None = None):
        super().__init__()
        self.use_esem, self.use_einst = use_esem, use_einst
        self.semantic = SemanticEdge(hidden, esem_hidden) if use_esem else None
        self.instruction = InstructionEdge(hidden) if use_einst else None
        self.omega = nn.Parameter(torch.full((2,), float(omega_init)))  # omega_1, omega_2

    def active_terms(self) -> list[tuple[int, str]]:
        """(omega index, term name) of each term in use; a switched-off term's omega is in no
        forward (only weight decay moves it)."""
        return [(k, name) for k, (name, on) in enumerate(zip(self.TERMS, (self.use_esem, self.use_einst))) if on]

    def forward(self, v: torch.Tensor, pooled_text: torch.Tensor, e_geo: torch.Tensor):
        terms = {"E_geo": e_geo}
        e = e_geo
        if self.semantic is not None:
            terms["E_sem"] = self.semantic(v)
            e = e + self.omega[0] * terms["E_sem"]
        if self.instruction is not None:
            terms["E_inst"] = self.instruction(v, pooled_text)
            e = e + self.omega[1] * terms["E_inst"]
        terms["E"] = e
        return e, terms
