"""Corridor networks on a lattice of interior lines, and their junctions (L, T, X).

Lines split the house into cells no smaller than a room between two corridors. A random
spanning tree over the interior lattice nodes, plus extra edges and stubs to the outer
walls, gives a connected corridor network whose nodes are corners (L), T and X junctions.
"""

from __future__ import annotations

from dgnav.sim.scene_spec import Junction


def quantise(value: float, step: float = 0.05) -> float:
    """Quantise a coordinate to ``step`` metres (keeps specs tidy and on the 5 cm grid)."""
    return round(round(value / step) * step, 4)


def lattice_lines(rng, length_m: float, cfg) -> list[float]:
    """Interior line positions splitting ``[0, length]`` into cells >= ``min_cell_m``."""
    spacing = rng.uniform(cfg.line_spacing_min_m, cfg.line_spacing_max_m)
    n_cells = min(max(1, int(round(length_m / spacing))), int(length_m // cfg.min_cell_m))
    if n_cells <= 1:
        return []
    base = length_m / n_cells
    lines, prev = [], 0.0
    for k in range(1, n_cells):
        pos = quantise(base * k + rng.uniform(-0.15, 0.15) * base)
        lo, hi = prev + cfg.min_cell_m, length_m - (n_cells - k) * cfg.min_cell_m
        pos = quantise(min(max(pos, lo), hi))
        lines.append(pos)
        prev = pos
    return lines


class UnionFind:
    def __init__(self):
        self.parent = {}

    def find(self, a):
        self.parent.setdefault(a, a)
        while self.parent[a] != a:
            self.parent[a] = self.parent[self.parent[a]]
            a = self.parent[a]
        return a

    def union(self, a, b) -> bool:
        ra, rb = self.find(a), self.find(b)
        if ra == rb:
            return False
        self.parent[rb] = ra
        return True


def choose_corridors(rng, xs, ys, cfg):
    """Chosen lattice edges as (node_a, node_b) pairs of (x, y) points.

    ``xs`` / ``ys`` include the outer walls 0 and W / D; interior lines are xs[1:-1], ys[1:-1].
    """
    vx, hy = xs[1:-1], ys[1:-1]
    edges = [((x, ys[j]), (x, ys[j + 1])) for x in vx for j in range(len(ys) - 1)]
    edges += [((xs[i], y), (xs[i + 1], y)) for y in hy for i in range(len(xs) - 1)]
    if not edges:
        return []
    if not vx or not hy:  # parallel lines only: one full-length corridor keeps them connected
        line = rng.integers(len(vx) or len(hy))
        key = (lambda e: e[0][0] == vx[line]) if vx else (lambda e: e[0][1] == hy[line])
        return [e for e in edges if key(e)]
    interior = {(x, y) for x in vx for y in hy}
    inner = [e for e in edges if e[0] in interior and e[1] in interior]
    stubs = [e for e in edges if not (e[0] in interior and e[1] in interior)]
    uf, chosen = UnionFind(), []
    for k in rng.permutation(len(inner)):
        a, b = inner[k]
        if uf.union(a, b) or rng.random() < cfg.p_extra_corridor:
            chosen.append(inner[k])
    chosen += [e for e in stubs if rng.random() < cfg.p_stub]
    if len(chosen) < 2:
        extra = [e for e in stubs if e not in chosen]
        for k in rng.permutation(len(extra))[: 2 - len(chosen)]:
            chosen.append(extra[k])
    return sorted(chosen)


def junctions(chosen, corridor_width_m: float) -> list[Junction]:
    """Corridor nodes where corridors meet at a corner (L), three ways (T) or four (X).

    A T or X is placed at the lattice node. At an L the corridor pieces overlap only on the
    inside of the turn (the room on the outside keeps its corner), so the junction is placed
    a quarter corridor width into the turn, where the corridor is free.
    """
    directions: dict[tuple, set] = {}
    for a, b in chosen:
        axis = "v" if a[0] == b[0] else "h"
        directions.setdefault(a, set()).add(axis + "+")
        directions.setdefault(b, set()).add(axis + "-")
    out = []
    for node, dirs in sorted(directions.items()):
        kind = {4: "X", 3: "T"}.get(len(dirs))
        if len(dirs) == 2 and {d[0] for d in dirs} == {"v", "h"}:
            kind = "L"
        if not kind:
            continue
        x, y = node
        if kind == "L":
            step = corridor_width_m / 4
            x += step if "h+" in dirs else -step
            y += step if "v+" in dirs else -step
        out.append(Junction((round(x, 4), round(y, 4)), kind))
    return out
