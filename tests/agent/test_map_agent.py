import math

import numpy as np
import pytest

from dgnav.agent.map_agent import EpisodeRecord, MapAgentConfig, run_episode, summarise
from dgnav.agent.teacher import GeodesicTeacher
from dgnav.errors import ConfigError
from dgnav.mapping.adaptive import GammaConfig
from dgnav.sim.env import EnvConfig, NavEnv
from dgnav.sim.navmesh import NavMesh
from dgnav.sim.world import WorldConfig
from tests.conftest import make_scene


class FanWaypoints:
    """Four candidates 1.5 m away: ahead, left, right and behind (relative to the heading)."""

    needs_observation = False

    def candidates(self, position, heading_rad, observation=None):
        return np.array([0.0, math.pi / 2, -math.pi / 2, math.pi]), np.full(4, 1.5)


class Episode:
    """The fields run_episode and episode_metrics use."""

    episode_id, trajectory_id, scene_id = "e1", "t1", "test_room"
    start_xy, start_heading_rad = (1.0, 2.0), 0.0
    goal_xy = (5.0, 2.0)
    reference_path_xy = np.array([[1.0, 2.0], [5.0, 2.0]])
    geodesic_distance_m = 4.0

    def to_task(self):
        from dgnav.sim.env import NavTask

        return NavTask(self.scene_id, self.start_xy, self.start_heading_rad, self.goal_xy, self.episode_id)


def run(gamma=0.5, steps=15, goal=(5.0, 2.0)):
    scene = make_scene()
    env = NavEnv(scene, EnvConfig(world=WorldConfig(resolution_px=8)))
    ep = Episode()
    ep.goal_xy = goal
    nav = NavMesh.from_scene(scene)
    cfg = MapAgentConfig(max_planning_steps=steps, gamma=GammaConfig(gamma_fix=gamma), keep_snapshot=True)
    rec = run_episode(env, ep, FanWaypoints(), GeodesicTeacher(nav, goal), cfg, np.random.default_rng(0))
    env.close()
    return rec


def test_teacher_walks_to_the_goal_and_stops():
    rec = run()
    assert rec.end_reason == "stop" and rec.called_stop
    assert rec.metrics["SR"] == 1.0 and rec.metrics["NE"] < 1.5
    # hops along +x to each ghost 1.5 m ahead, stopping one 0.25 m step short of it:
    # (1, 2) -> 2.25 -> 3.5 -> 4.75, which is within 1.5 m of the goal: STOP at step 4
    assert rec.planning_steps == 4 and rec.num_visited == 4
    assert np.allclose(rec.trajectory[-1], [4.75, 2.0]) and rec.metrics["TL"] == pytest.approx(3.75)
    assert rec.num_nodes == rec.num_visited + rec.num_ghosts == len(rec.snapshot["visited"]) + len(
        rec.snapshot["ghosts"])
    assert rec.steps == len(rec.trajectory) - 1 + 1  # forward moves + STOP, no turns needed
    assert all(g == 0.5 for g in rec.gammas)


class AheadTrustingTheStart:
    """Takes the ghost farthest along +x each step and gives the start node (0) all the stop probability,
    so at the end of the budget the agent walks back to the start to stop."""

    def decide(self, graph, current, position, heading_rad, observation=None):
        ids = graph.ghost_ids()
        return ids[int(np.argmax(graph.ghost_positions()[:, 0]))], float(current == 0)


@pytest.mark.parametrize("max_steps, end_reason, called_stop", [(500, "budget", True), (15, "step_cap", False)])
def test_a_step_cap_on_the_walk_to_the_stop_node_ends_the_episode_as_step_cap(max_steps, end_reason, called_stop):
    """Two hops of 5 forward steps along +x, then the walk back to node 0 (12 turns, then 9 steps: it
    counts as reached within 0.25 m) and STOP: 32 actions, so a cap of 15 ends the episode on the walk,
    before STOP (docs/design.md 2.1 step 8)."""
    env = NavEnv(make_scene(), EnvConfig(world=WorldConfig(resolution_px=8), max_steps=max_steps))
    cfg = MapAgentConfig(max_planning_steps=3, gamma=GammaConfig(gamma_fix=0.5))
    rec = run_episode(env, Episode(), FanWaypoints(), AheadTrustingTheStart(), cfg, np.random.default_rng(0))
    env.close()
    assert rec.planning_steps == 3 and rec.num_visited == 3
    assert (rec.end_reason, rec.called_stop, rec.metrics["SR"]) == (end_reason, called_stop, 0.0)
    assert rec.steps == min(max_steps, 32)


def test_osr_asks_the_geodesic_ne_uses_not_the_fast_marching_estimate(monkeypatch):
    """The walk passes 1.5 m from the goal and ends back near the start, 3.75 m away: an oracle success by
    NE's geodesic however long the navmesh's fast estimate (``distance_to_goal``) runs."""
    monkeypatch.setattr(NavMesh, "distance_to_goal", lambda self, xy, goal_xy: math.inf)
    env = NavEnv(make_scene(), EnvConfig(world=WorldConfig(resolution_px=8)))
    cfg = MapAgentConfig(max_planning_steps=3, gamma=GammaConfig(gamma_fix=0.5))
    rec = run_episode(env, Episode(), FanWaypoints(), AheadTrustingTheStart(), cfg, np.random.default_rng(0))
    env.close()
    assert rec.metrics["NE"] == pytest.approx(3.75) and (rec.metrics["OSR"], rec.metrics["SR"]) == (1.0, 0.0)


def test_budget_exhausted_goes_to_the_best_visited_node():
    rec = run(steps=2)
    assert rec.end_reason == "budget" and rec.called_stop
    # one hop, then the last step scores node 1 (the nearest the goal) and stops there
    assert rec.planning_steps == 2 and rec.num_visited == 2
    assert np.allclose(rec.trajectory[-1], [2.25, 2.0])


def hand_record(metrics, num_nodes, steps, collisions, sigmas, gammas) -> EpisodeRecord:
    return EpisodeRecord(
        episode_id="e", trajectory_id="t", scene_id="s", metrics=metrics, num_nodes=num_nodes, num_visited=1,
        num_ghosts=num_nodes - 1, steps=steps, collisions=collisions, planning_steps=len(gammas), called_stop=True,
        end_reason="stop", sigmas=sigmas, gammas=gammas, node_counts=[num_nodes] * len(gammas),
        actions=[-1] * len(gammas), stop_probs=[0.5] * len(gammas), trajectory=[[0.0, 0.0]])


def test_summary_reports_percentages_and_nodes():
    a = hand_record({"TL": 3.75, "NE": 0.5, "OSR": 1.0, "SR": 1.0, "SPL": 0.8, "nDTW": 0.9, "SDTW": 0.72},
                    num_nodes=9, steps=16, collisions=0, sigmas=[0.2, math.nan, 0.4], gammas=[0.5, 0.5, 0.5])
    b = hand_record({"TL": 1.25, "NE": 3.5, "OSR": 1.0, "SR": 0.0, "SPL": 0.0, "nDTW": 0.4, "SDTW": 0.0},
                    num_nodes=4, steps=6, collisions=3, sigmas=[0.9], gammas=[0.25])
    s = summarise([a, b])
    # rates in %, lengths in metres, counts as means over episodes; sigma and gamma pooled over all
    # planning steps (not a mean of per-episode means: 0.6 and 0.375), undefined sigmas left out
    assert s == pytest.approx({"TL": 2.5, "NE": 2.0, "OSR": 100.0, "SR": 50.0, "SPL": 40.0, "nDTW": 65.0,
                               "SDTW": 36.0, "N_node": 6.5, "steps": 11.0, "collisions": 1.5, "sigma_mean": 0.5,
                               "gamma_mean": 0.4375, "episodes": 2})
    assert math.isnan(summarise([hand_record(a.metrics, 3, 4, 0, [math.nan], [0.5])])["sigma_mean"])
    assert summarise([]) == {}
    # a real episode's record summarises to its own metrics
    rec = run()
    one = summarise([rec])
    assert one["SR"] == 100.0 and one["TL"] == pytest.approx(rec.metrics["TL"]) and one["N_node"] == rec.num_nodes


def test_config_validation():
    with pytest.raises(ConfigError, match="max_planning_steps"):
        MapAgentConfig(max_planning_steps=0)


def test_reference_path_teacher_follows_the_path_not_the_goal():
    from dgnav.agent.teacher import ReferencePathTeacher, make_teacher
    from dgnav.mapping.topo_graph import TopoGraph

    nav = NavMesh.from_scene(make_scene())
    g = TopoGraph()
    g.add_visited((1.0, 2.0))
    g.update(0, [(2.5, 2.0), (2.0, 3.0)], gamma_m=0.3)  # ghost 0 straight to the goal, ghost 1 toward the detour
    ref = np.array([[1.0, 2.0], [3.0, 3.5], [5.0, 2.0]])
    spl, ndtw = GeodesicTeacher(nav, (5.0, 2.0)), ReferencePathTeacher(nav, (5.0, 2.0), ref, lookahead_m=2.5)
    assert spl.choose(g, (1.0, 2.0)) == 0 and ndtw.choose(g, (1.0, 2.0)) == 1
    assert ndtw.choose(g, (4.6, 2.2)) is None  # at the end of the path, near the goal
    assert ndtw.progress == 2
    assert isinstance(make_teacher("spl", nav, Episode()), GeodesicTeacher)
    with pytest.raises(ValueError):
        make_teacher("dtw", nav, Episode())


@pytest.mark.parametrize("deg, view", [(0.0, 0), (14.0, 0), (16.0, 1), (-14.0, 0), (-16.0, 11), (90.0, 3),
                                       (-90.0, 9), (180.0, 6), (-175.0, 6), (344.0, 11), (346.0, 0)])
def test_candidate_view_is_the_nearest_view_centre(deg, view):
    """View k looks at k * 30 deg (counter-clockwise): a candidate belongs to the view whose centre is
    nearest, i.e. the sector k * 30 +- 15 deg, negative angles wrapping to views 6..11."""
    from dgnav.agent.map_agent import candidate_view

    assert candidate_view(math.radians(deg)) == view


class NoWaypoints:
    needs_observation = False

    def candidates(self, position, heading_rad, observation=None):
        return np.zeros(0), np.zeros(0)


class StopAtOnce:
    def decide(self, graph, current, position, heading_rad, observation=None):
        return None, 0.5


def test_stop_with_no_ghost_on_the_map_ends_as_no_ghost():
    env = NavEnv(make_scene(), EnvConfig(world=WorldConfig(resolution_px=8)))
    rec = run_episode(env, Episode(), NoWaypoints(), StopAtOnce(), MapAgentConfig(), np.random.default_rng(0))
    env.close()
    assert (rec.end_reason, rec.called_stop, rec.planning_steps, rec.num_ghosts) == ("no_ghost", True, 1, 0)


class RecordingTeacher(GeodesicTeacher):
    """The geodesic teacher, keeping every ghost's sources at each decision."""

    def __init__(self, *args):
        super().__init__(*args)
        self.sources = []

    def decide(self, graph, current, position, heading_rad=0.0, observation=None):
        self.sources.append({g: list(graph.ghosts[g].sources) for g in graph.ghost_ids()})
        return super().decide(graph, current, position, heading_rad, observation)


def test_ghost_sources_and_step_snapshots():
    """Each candidate's source is (the node it was seen from, the view it lies in): the fan's ahead,
    left, right and behind candidates are views 0, 3, 9 and 6. snapshot_steps=k keeps the first k steps."""
    scene = make_scene()
    env = NavEnv(scene, EnvConfig(world=WorldConfig(resolution_px=8)))
    policy = RecordingTeacher(NavMesh.from_scene(scene), (5.0, 2.0))
    cfg = MapAgentConfig(gamma=GammaConfig(gamma_fix=0.5), snapshot_steps=2)
    rec = run_episode(env, Episode(), FanWaypoints(), policy, cfg, np.random.default_rng(0))
    env.close()
    assert policy.sources[0] == {0: [(0, 0)], 1: [(0, 3)], 2: [(0, 9)], 3: [(0, 6)]}
    assert rec.planning_steps == 4 and [s["step"] for s in rec.step_snapshots] == [1, 2]
