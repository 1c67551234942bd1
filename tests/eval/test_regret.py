import numpy as np
import pytest

from dgnav.agent.teacher_eval import oracle_factory
from dgnav.data.store import Benchmark
from dgnav.errors import ConfigError, DatasetError
from dgnav.eval.evaluate import EvalConfig, Models, evaluate
from dgnav.eval.records import read_records
from dgnav.eval.regret import TeacherShadow, agreement_by_target, first_big_regret, regret_by_step, step_regret


def note(here, ghosts, choice, teacher):
    return {"here_m": here, "ghost_m": {str(g): d for g, d in ghosts.items()}, "choice": choice, "teacher": teacher}


def test_step_regret_measures_the_move_against_the_best_ghost():
    assert step_regret(note(5.0, {1: 4.0, 2: 7.5}, 2, 1)) == {"agreement": False, "regret_m": 3.5, "closer": False}
    assert step_regret(note(5.0, {1: 4.0, 2: 7.5}, 1, 1)) == {"agreement": True, "regret_m": 0.0, "closer": True}
    # the policy stops where the teacher moves on: no move to measure
    assert step_regret(note(5.0, {1: 4.0}, -1, 1)) == {"agreement": False, "regret_m": None, "closer": None}
    # the teacher stops, the policy moves: it is measured as getting closer or not, not as regret
    assert step_regret(note(1.0, {1: 0.5}, 1, -1)) == {"agreement": False, "regret_m": None, "closer": True}
    assert step_regret(note(1.0, {1: None}, 1, -1))["closer"] is None  # an unreachable ghost


def test_regret_by_step_pools_the_late_steps_and_finds_the_first_lost_move():
    a = {"episode_id": "a", "shadow": [note(9.0, {1: 8.0, 2: 9.5}, 1, 1), note(8.0, {3: 6.0, 4: 9.0}, 4, 3),
                                       note(9.0, {5: 8.5}, 5, 5)]}
    b = {"episode_id": "b", "shadow": [note(6.0, {1: 5.0, 2: 7.0}, 2, 1), note(7.0, {3: 4.0}, -1, 3)]}
    rows = regret_by_step([a, b], last_bucket=2)
    assert [r["step"] for r in rows] == ["1", "2+"]
    assert rows[0]["steps"] == 2 and rows[0]["agreement"] == 50.0
    assert rows[0]["median_regret_m"] == pytest.approx(1.0)  # regrets 0 and 2
    assert rows[0]["closer"] == 50.0 and rows[0]["big_regret"] == 50.0
    assert rows[1]["steps"] == 3 and rows[1]["agreement"] == pytest.approx(100 / 3)
    assert rows[1]["mean_regret_m"] == pytest.approx(1.5)  # 3.0 and 0.0 (b's STOP has none)
    # on route: every earlier step agreed; off route: after a disagreement
    assert (rows[0]["on_route_agreement"], rows[0]["on_route_steps"]) == (50.0, 2)
    assert (rows[0]["off_route_agreement"], rows[0]["off_route_steps"]) == (None, 0)
    assert (rows[1]["on_route_agreement"], rows[1]["on_route_steps"]) == (0.0, 1)  # a's step 2
    assert (rows[1]["off_route_agreement"], rows[1]["off_route_steps"]) == (50.0, 2)  # a's step 3, b's step 2
    assert first_big_regret(a) == 2 and first_big_regret(b) == 1
    assert first_big_regret({"shadow": [note(3.0, {1: 2.0}, 1, 1)]}) is None
    with pytest.raises(DatasetError, match="episode x: no teacher shadow"):
        regret_by_step([{"episode_id": "x"}])


def test_the_teacher_shadowing_itself_has_no_regret(smoke_benchmark, tmp_path):
    root = smoke_benchmark[0]
    models = Models(oracle_factory(Benchmark(root)))
    assert "teacher_shadow" not in EvalConfig().to_dict()  # evaluations claimed before the option still match
    evaluate(root, tmp_path, EvalConfig(policy="teacher", max_episodes=3, teacher_shadow=True), models,
             progress=False)
    records = read_records(tmp_path / "records.jsonl")
    assert all(len(r["shadow"]) == r["planning_steps"] for r in records)
    rows = regret_by_step(records)
    assert all(r["agreement"] == 100.0 for r in rows)
    assert all(r["mean_regret_m"] in (None, 0.0) for r in rows)
    assert [first_big_regret(r) for r in records] == [None] * 3


class _Always:
    """A policy that always picks ghost 7 (stop score 0.5)."""

    def decide(self, graph, current, position, heading_rad, observation=None):
        return 7, 0.5


class _Teacher:
    """A teacher that picks ghost 3, or stops once ``stop`` is set."""

    stop = False

    def ghost_distances(self, graph):
        return {3: 1.0, 7: 2.0}

    def choose(self, graph, position):
        return None if self.stop else 3

    def distance_m(self, position):
        return 4.0


def test_take_over_executes_the_teachers_first_choices_and_notes_the_policys():
    teacher = _Teacher()
    shadow = TeacherShadow(_Always(), teacher, take_over=2)
    assert [shadow.decide(None, 0, (0, 0), 0.0) for _ in range(3)] == [(3, 0.5), (3, 0.5), (7, 0.5)]
    assert [(s["choice"], s["teacher"]) for s in shadow.steps] == [(7, 3)] * 3
    teacher.stop = True
    assert TeacherShadow(_Always(), teacher, take_over=1).decide(None, 0, (0, 0), 0.0) == (None, 0.5)

    class Request:
        graph, position = None, (0, 0)

    teacher.stop = False
    shadows = [TeacherShadow(_Always(), teacher, take_over=k) for k in (0, 1)]
    decide = TeacherShadow.shadowed(lambda policies, requests: [p.decide(None, 0, (0, 0), 0.0) for p in policies])
    assert decide(shadows, [Request(), Request()]) == [(7, 0.5), (3, 0.5)]  # lock-step: the same rule
    assert decide(shadows, [Request(), Request()]) == [(7, 0.5), (7, 0.5)]


def test_teacher_first_needs_the_shadow_and_is_claimed_only_when_on():
    assert "teacher_first" not in EvalConfig(teacher_shadow=True).to_dict()
    assert EvalConfig(teacher_shadow=True, teacher_first=2).to_dict()["teacher_first"] == 2
    with pytest.raises(ConfigError, match="teacher_first"):
        EvalConfig(teacher_first=1)
    with pytest.raises(ConfigError, match="teacher_first"):
        EvalConfig(teacher_shadow=True, teacher_first=-1)


def test_mix_executes_the_teachers_choice_at_the_drawn_share_of_decisions():
    teacher = _Teacher()
    n = 4000
    shadow = TeacherShadow(_Always(), teacher, mix_p=0.3, rng=np.random.default_rng(5))
    executed = np.array([shadow.decide(None, 0, (0, 0), 0.0)[0] for _ in range(n)])
    assert set(executed) == {3, 7}
    teachers = executed == 3
    # binomial sd sqrt(0.3 * 0.7 / 4000) = 0.0072: +-0.03 is 4 sd, and a probability of 0.25, 0.35 or
    # 1 - 0.3 falls outside it
    assert abs(teachers.mean() - 0.3) < 0.03
    # drawn at every decision, not once a run: each quarter of the decisions holds its share (sd 0.0145)
    assert all(abs(q.mean() - 0.3) < 0.06 for q in np.split(teachers, 4))
    assert all(s["choice"] == 7 for s in shadow.steps)  # the notes keep the policy's own choice
    late = TeacherShadow(_Always(), teacher, take_over=100, mix_p=0.3, rng=np.random.default_rng(6))
    executed = np.array([late.decide(None, 0, (0, 0), 0.0)[0] for _ in range(100 + n)])
    assert np.all(executed[:100] == 3) and abs(np.mean(executed[100:] == 3) - 0.3) < 0.03  # mixed after it
    always = TeacherShadow(_Always(), teacher, take_over=1, mix_p=1.0, rng=np.random.default_rng(0))
    assert [always.decide(None, 0, (0, 0), 0.0)[0] for _ in range(3)] == [3, 3, 3]
    with pytest.raises(ValueError, match="rng"):
        TeacherShadow(_Always(), teacher, mix_p=0.5)


def test_teacher_mix_needs_the_shadow_a_probability_and_is_claimed_only_when_on():
    assert "teacher_mix" not in EvalConfig(teacher_shadow=True).to_dict()
    assert EvalConfig(teacher_shadow=True, teacher_mix=0.5).to_dict()["teacher_mix"] == 0.5
    for bad in ({"teacher_mix": 0.5}, {"teacher_shadow": True, "teacher_mix": 1.5}):
        with pytest.raises(ConfigError, match="teacher_mix"):
            EvalConfig(**bad)
    from dgnav.mapping.adaptive import GammaConfig
    from dgnav.stages import eval_tag

    tag = eval_tag("R2R_CE", "val_unseen", GammaConfig(), teacher_shadow=True, teacher_mix=0.5)
    assert tag == "R2R_CE_val_unseen_fixed0.5_learned_shadow_teacher_mix0.5"


def test_agreement_by_target_tells_new_ghosts_from_earlier_ones_on_and_off_route():
    # a: agrees at step 1 (new ghost 1); step 2 the teacher goes back to ghost 2 (left at step 1), the
    # policy takes new ghost 3; off route at step 3 the teacher goes back to 4, and the policy does too
    a = {"episode_id": "a", "shadow": [note(9.0, {1: 8.0, 2: 9.5}, 1, 1), note(8.0, {2: 6.0, 3: 9.0, 4: 9.0}, 3, 2),
                                       note(9.0, {2: 6.0, 4: 8.5, 5: 9.0}, 4, 4)]}
    # b: stops at step 1 where the teacher moves on to a new ghost
    b = {"episode_id": "b", "shadow": [note(6.0, {1: 5.0}, -1, 1)]}
    rows = {(r["route"], r["target"]): r for r in agreement_by_target([a, b])}
    on_new, on_back = rows[("on", "new ghost")], rows[("on", "earlier ghost")]
    assert (on_new["steps"], on_new["agreement"]) == (2, 50.0)  # a's step 1 agrees, b's STOP does not
    assert (on_back["steps"], on_back["agreement"]) == (1, 0.0)  # a's step 2
    assert on_new["teacher_share"] == pytest.approx(200 / 3) and on_new["policy_share"] == pytest.approx(200 / 3)
    assert rows[("on", "STOP")]["policy_share"] == pytest.approx(100 / 3) and rows[("on", "STOP")]["agreement"] is None
    off_back = rows[("off", "earlier ghost")]
    assert (off_back["steps"], off_back["agreement"], off_back["teacher_share"]) == (1, 100.0, 100.0)
    assert rows[("off", "new ghost")]["agreement"] is None and rows[("off", "new ghost")]["policy_share"] == 0.0


def test_ghost_zero_is_a_ghost_like_any_other():
    """Ghost ids start at 0 (TopoGraph): a move to ghost 0 is measured, and a teacher heading for
    ghost 0 is moving, so the policy's move there or elsewhere has a regret."""
    assert step_regret(note(5.0, {0: 4.0, 1: 7.5}, 0, 1)) == {"agreement": False, "regret_m": 0.0, "closer": True}
    assert step_regret(note(5.0, {0: 4.0, 1: 7.5}, 1, 0)) == {"agreement": False, "regret_m": 3.5, "closer": False}
    rows = regret_by_step([{"episode_id": "z", "shadow": [note(5.0, {0: 4.0, 1: 7.5}, 1, 0)]}])
    assert rows[0]["mean_regret_m"] == pytest.approx(3.5) and rows[0]["big_regret"] == 100.0
    assert first_big_regret({"shadow": [note(5.0, {0: 4.0, 1: 7.5}, 1, 0)]}) == 1


def test_shadow_notes_keep_unreachable_distances_as_none():
    """An infinite geodesic (an unreachable ghost or place) is noted as None, so records stay JSON and
    the ghost is left out of the regret's best ghost."""
    import json

    class Walled(_Teacher):
        def ghost_distances(self, graph):
            return {3: 1.0, 7: float("inf")}

        def distance_m(self, position):
            return float("inf")

    shadow = TeacherShadow(_Always(), Walled())
    shadow.decide(None, 0, (0, 0), 0.0)
    assert shadow.steps[0] == {"here_m": None, "ghost_m": {"3": 1.0, "7": None}, "choice": 7, "teacher": 3}
    json.dumps(shadow.steps, allow_nan=False)
    assert step_regret(shadow.steps[0]) == {"agreement": False, "regret_m": None, "closer": None}

