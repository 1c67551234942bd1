"""Training curves from a run's history (``planners/<name>/history.json``)."""

from __future__ import annotations

import numpy as np
from matplotlib.figure import Figure


def draw_omegas(histories: dict[str, dict]) -> Figure:
    """The learned fusion weights omega_1 (E_sem, solid) and omega_2 (E_inst, dashed) of every
    layer over the epochs, one panel per run; epoch 0 is the initial value."""
    fig = Figure(figsize=(4.2 * len(histories), 4.3))
    axes = np.atleast_1d(fig.subplots(1, len(histories), squeeze=False)[0])
    for ax, (name, history) in zip(axes, histories.items()):
        rows = history["epochs"]
        if not rows:
            raise ValueError(f"draw_omegas: run {name!r} has no finished epoch")
        planner = history.get("config", {}).get("planner", {})
        omega_init = planner.get("omega_init", 0.1)
        terms = [(t, style) for t, style, key in (("sem", "-", "use_esem"), ("inst", "--", "use_einst"))
                 if planner.get(key, True)]  # a switched-off term's omega takes no part: not drawn
        layers = sorted({int(k.rsplit("_l", 1)[1]) for k in rows[0] if k.startswith(("omega_sem_l", "omega_inst_l"))})
        epochs = np.arange(len(rows) + 1)
        for layer in layers:
            color = f"C{layer}"
            for term, style in terms:
                values = [omega_init] + [r[f"omega_{term}_l{layer}"] for r in rows]
                ax.plot(epochs, values, style, color=color, marker="o", ms=3,
                        label=f"layer {layer} omega_{'1 (E_sem)' if term == 'sem' else '2 (E_inst)'}")
        ax.axhline(0.0, color="0.6", lw=0.6)
        ax.set_xlabel("epoch")
        ax.set_ylabel("omega")
        ax.set_title(f"{name}: learned fusion weights", fontsize=9)
        ax.set_xticks(epochs)
        ax.legend(fontsize=6, ncol=2, loc="upper center", bbox_to_anchor=(0.5, -0.2))  # below: never over a curve
    fig.tight_layout()
    return fig
