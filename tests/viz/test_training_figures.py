from dgnav.viz.training import draw_omegas
from tests.viz.test_figures import assert_not_blank


def test_omega_figure_draws_only_the_terms_a_run_trains(tmp_path):
    rows = [{"epoch": e, **{f"omega_{t}_l{k}": 0.1 + 0.01 * e * k for t in ("sem", "inst") for k in range(2)}}
            for e in (1, 2)]
    inst_only = [{k: v for k, v in r.items() if not k.startswith("omega_sem")} for r in rows]  # as logged
    fig = draw_omegas({"dgnav": {"config": {"planner": {}}, "epochs": rows},
                       "esem": {"config": {"planner": {"use_einst": False}}, "epochs": rows},
                       "einst": {"config": {"planner": {"use_esem": False}}, "epochs": inst_only}})
    a, b, c = fig.axes
    # per layer and term, plus the zero line
    assert len(a.lines) == 2 * 2 + 1 and len(b.lines) == 2 + 1 and len(c.lines) == 2 + 1
    fig.savefig(tmp_path / "omegas.png", dpi=80)
    assert_not_blank(tmp_path / "omegas.png")
