"""The paper's published numbers (R2R-CE / RxR-CE val_unseen), for reference next to ours.

Copied from the DGNav paper's Tables I, III-VI. They were measured on Matterport3D scenes in
Habitat with a BERT-sized planner; ours are measured on our generated benchmark, so the rows
are shown side by side for shape, never as a target. Keys follow
:data:`dgnav.eval.tables.COLUMN_LABELS`.
"""

from __future__ import annotations


def _row(keys: str, values) -> dict[str, float]:
    return dict(zip(keys.split(), values))


TABLE_I = {  # R2R-CE val_unseen
    "ETPNav (paper)": _row("TL NE OSR SR SPL", (11.99, 4.71, 65, 57, 49)),
    "DGNav (paper, dynamic gamma)": _row("TL NE OSR SR SPL", (11.64, 4.66, 65, 59, 50)),  # = its Table IV "Dynamic"
}

TABLE_III = {  # (strategy, function) -> N_node NE OSR SR SPL
    "global linear": _row("num_nodes NE OSR SR SPL", (27.50, 4.72, 63.30, 57.10, 49.43)),
    "conditional linear": _row("num_nodes NE OSR SR SPL", (23.88, 4.66, 64.82, 58.56, 50.08)),
    "conditional sigmoid": _row("num_nodes NE OSR SR SPL", (28.29, 4.75, 63.24, 57.10, 49.19)),
    "conditional exponential": _row("num_nodes NE OSR SR SPL", (24.73, 4.73, 64.55, 58.02, 50.03)),
}

TABLE_IV_R2R = {
    "fixed 0.25": _row("num_nodes TL NE OSR SR SPL", (31.61, 11.56, 4.76, 62.43, 56.39, 49.23)),
    "fixed 0.40": _row("num_nodes TL NE OSR SR SPL", (25.90, 11.46, 4.75, 63.19, 56.66, 49.03)),
    "fixed 0.50": _row("num_nodes TL NE OSR SR SPL", (23.14, 11.58, 4.69, 64.82, 58.02, 49.71)),
    "random": _row("num_nodes TL NE OSR SR SPL", (26.97, 11.42, 4.80, 62.43, 56.23, 48.88)),
    "dynamic": _row("num_nodes TL NE OSR SR SPL", (23.88, 11.64, 4.66, 64.82, 58.56, 50.08)),
}

TABLE_IV_RXR = {
    "fixed 0.25": _row("num_nodes NE SR SPL nDTW SDTW", (46.67, 6.07, 53.07, 44.08, 61.55, 43.98)),
    "fixed 0.40": _row("num_nodes NE SR SPL nDTW SDTW", (37.40, 6.02, 53.35, 44.07, 61.53, 44.21)),
    "fixed 0.50": _row("num_nodes NE SR SPL nDTW SDTW", (32.62, 6.01, 53.43, 44.11, 61.87, 44.25)),
    "random": _row("num_nodes NE SR SPL nDTW SDTW", (39.16, 6.04, 53.04, 43.84, 60.83, 44.00)),
    "dynamic": _row("num_nodes NE SR SPL nDTW SDTW", (33.98, 6.00, 53.78, 44.37, 62.04, 44.49)),
}

TABLE_V = {  # (E_sem, E_inst) -> steps TL NE OSR SR SPL
    (False, False): _row("steps TL NE OSR SR SPL", (80.04, 11.44, 4.76, 63.62, 56.82, 48.74)),
    (True, False): _row("steps TL NE OSR SR SPL", (71.00, 10.38, 4.80, 61.94, 55.85, 49.52)),
    (False, True): _row("steps TL NE OSR SR SPL", (77.38, 11.05, 4.88, 61.77, 56.01, 48.71)),
    (True, True): _row("steps TL NE OSR SR SPL", (80.36, 11.64, 4.66, 64.82, 58.56, 50.08)),
}

TABLE_VI = {  # (gate, dropout, annealing) -> TL NE OSR SR SPL
    (False, False, False): _row("TL NE OSR SR SPL", (11.64, 4.70, 64.82, 58.56, 50.08)),
    (True, False, False): _row("TL NE OSR SR SPL", (12.35, 4.77, 64.82, 58.40, 49.28)),
    (True, True, False): _row("TL NE OSR SR SPL", (14.08, 4.71, 66.83, 58.56, 47.21)),
    (True, True, True): _row("TL NE OSR SR SPL", (13.55, 4.60, 67.43, 59.11, 48.16)),
}
