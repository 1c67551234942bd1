"""Lock-step episodes (run_episodes): a batched planner decision per round gives the same
episodes as running them one at a time."""

import math

import numpy as np
import pytest
import torch

from dgnav.agent.map_agent import MapAgentConfig, run_episode, run_episodes
from dgnav.agent.policies import PlannerPolicy
from dgnav.model.policy import DGNavPlanner, PlannerConfig
from dgnav.model.view_encoder import ViewEncoder, ViewEncoderConfig
from dgnav.sim.env import EnvConfig, NavEnv
from dgnav.sim.world import WorldConfig
from tests.agent.test_map_agent import Episode
from tests.conftest import make_scene


class VaryingWaypoints:
    """2-5 candidates whose angles and count depend on the position, so graphs differ in size."""

    needs_observation = False

    def candidates(self, position, heading_rad, observation=None):
        k = 2 + int(abs(position[0] * 7 + position[1] * 3)) % 4
        angles = np.linspace(-math.pi, math.pi, k, endpoint=False) + 0.3 * math.sin(position[0] + position[1])
        return angles, np.full(k, 1.2)


def episodes():
    out = []
    for i, (start, goal) in enumerate([((1.0, 2.0), (5.0, 2.0)), ((4.5, 1.0), (1.0, 3.0)), ((2.0, 3.0), (5.0, 1.0)),
                                       ((3.0, 2.0), (1.0, 1.0)), ((5.0, 3.0), (3.0, 1.0))]):
        e = Episode()
        e.episode_id, e.start_xy, e.goal_xy = f"e{i}", start, goal
        e.reference_path_xy = np.array([start, goal])
        e.geodesic_distance_m = float(np.linalg.norm(np.subtract(goal, start)))
        out.append(e)
    return out


ENV_CONFIG = EnvConfig(world=WorldConfig(resolution_px=8))


def tiny_planner_and_encoder(seed: int, **planner):
    torch.manual_seed(seed)
    cfg = PlannerConfig(hidden=32, heads=4, view_dim=8, dropout=0.0, **planner)
    return DGNavPlanner(cfg).eval(), ViewEncoder(ViewEncoderConfig(channels=(4,), feature_dim=8)).eval()


def one_at_a_time_and_in_lockstep(scene, one, many, decide_batch, config):
    """Records of job list ``one`` run one episode at a time, and of ``many`` in lock-step on 2 envs."""
    env = NavEnv(scene, ENV_CONFIG)
    records = [run_episode(env, j["episode"], j["waypoints"], j["policy"], config, j["rng"]) for j in one]
    env.close()
    envs = [NavEnv(scene, ENV_CONFIG) for _ in range(2)]
    batched = run_episodes(envs, many, decide_batch, config)
    for e in envs:
        e.close()
    return records, batched


@pytest.mark.slow
def test_lockstep_batched_planner_matches_one_episode_at_a_time():
    planner, encoder = tiny_planner_and_encoder(0, graph_layers=2, text_layers=1, pano_layers=1)
    words = [np.random.default_rng(i).normal(size=(6 + i, 384)).astype(np.float32) for i in range(5)]
    config = MapAgentConfig(max_planning_steps=6)

    def jobs():
        # sampled decisions (an untrained planner would STOP at once), each policy with its own seeded RNG
        return [{"episode": e, "waypoints": VaryingWaypoints(), "rng": np.random.default_rng(i),
                 "policy": PlannerPolicy(planner, encoder, w, sample=True, rng=np.random.default_rng(100 + i))}
                for i, (e, w) in enumerate(zip(episodes(), words))]

    one_by_one, batched = one_at_a_time_and_in_lockstep(make_scene(), jobs(), jobs(), PlannerPolicy.decide_batch,
                                                        config)

    assert [r.episode_id for r in batched] == [f"e{i}" for i in range(5)]
    assert max(r.planning_steps for r in one_by_one) >= 3  # the episodes really take several decisions
    assert len({r.num_nodes for r in one_by_one}) > 1
    for a, b in zip(one_by_one, batched):
        assert a.actions == b.actions and a.trajectory == b.trajectory and a.metrics == b.metrics
        assert np.allclose(a.stop_probs, b.stop_probs, atol=1e-5)


@pytest.mark.slow
def test_teacher_shadow_notes_the_same_steps_in_lockstep():
    from dgnav.agent.teacher import GeodesicTeacher
    from dgnav.eval.regret import TeacherShadow
    from dgnav.sim.navmesh import NavMesh

    planner, encoder = tiny_planner_and_encoder(1, graph_layers=1, text_layers=0, pano_layers=0)
    scene = make_scene()
    nav = NavMesh.from_scene(scene)
    config = MapAgentConfig(max_planning_steps=4)

    def jobs():
        return [{"episode": e, "waypoints": VaryingWaypoints(), "rng": np.random.default_rng(i),
                 "policy": TeacherShadow(PlannerPolicy(planner, encoder, np.ones((5, 384), np.float32), sample=True,
                                                       rng=np.random.default_rng(7 + i)),
                                         GeodesicTeacher(nav, e.goal_xy))}
                for i, e in enumerate(episodes()[:3])]

    one, many = jobs(), jobs()
    records, _ = one_at_a_time_and_in_lockstep(scene, one, many, TeacherShadow.shadowed(PlannerPolicy.decide_batch),
                                               config)
    assert max(r.planning_steps for r in records) >= 2
    for r, a, b in zip(records, one, many):
        assert len(a["policy"].steps) == r.planning_steps
        assert [s["choice"] for s in a["policy"].steps] == r.actions
        assert a["policy"].steps == b["policy"].steps
        for s in a["policy"].steps:  # the planner's probabilities of STOP and each ghost on the map
            assert set(s["policy_p"]) == {"-1", *s["ghost_m"]}
            assert sum(s["policy_p"].values()) == pytest.approx(1.0, abs=1e-3)
