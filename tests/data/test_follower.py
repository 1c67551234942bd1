import math

import numpy as np
import pytest

from dgnav.data.follower import follow_path
from dgnav.sim.env import MOVE_FORWARD, STOP, TURN_LEFT, TURN_RIGHT, EnvConfig, NavEnv, NavTask
from dgnav.sim.navmesh import NavMesh
from dgnav.sim.occupancy import Grid
from dgnav.sim.world import WorldConfig
from tests.conftest import built_house


@pytest.fixture(scope="module")
def house():
    return built_house(12)


def test_follower_reaches_most_graph_paths(house):
    _, nav, graph = house
    rng = np.random.default_rng(0)
    reached = 0
    for _ in range(40):
        a, b = rng.choice(graph.num_nodes, 2, replace=False)
        path = graph.nodes[graph.shortest_node_path(a, b)]
        result = follow_path(nav, path[0], rng.uniform(-3, 3), path, max_steps=2000)
        assert len(result.positions) == len(result.actions) + 1
        if result.reached:
            reached += 1
            assert result.actions[-1] == STOP and result.final_error_m <= 0.25
    assert reached >= 38


def test_follower_actions_replay_exactly_in_the_env(house):
    spec, nav, graph = house
    path = graph.nodes[graph.shortest_node_path(0, graph.num_nodes // 2)]
    result = follow_path(nav, path[0], 0.3, path, max_steps=2000)
    assert result.reached
    env = NavEnv(spec, EnvConfig(max_steps=5000, world=WorldConfig(resolution_px=8)))
    env.reset(options={"episode": NavTask(spec.scene_id, tuple(path[0]), 0.3)})
    replay = [env.position.copy()]
    for a in result.actions:
        env.act(a)
        replay.append(env.position.copy())
    assert np.allclose(np.array(replay), result.positions)
    env.close()


def _open_grid(blocked=None) -> NavMesh:
    """A 4 x 4 m grid of 5 cm cells, all navigable except the boolean mask ``blocked`` (no erosion)."""
    nav = NavMesh("grid", Grid(0.0, 0.0, 0.05, 80, 80), np.zeros((80, 80), bool), 0.0)
    nav.navigable = np.ones((80, 80), bool) if blocked is None else ~blocked
    return nav


def test_follower_turns_only_when_the_bearing_is_off_by_more_than_half_a_turn():
    """Facing 10 deg left of the waypoint (> 7.5 deg) it turns right once, then walks; facing
    5 deg off (< 7.5 deg) it walks at once."""
    nav = _open_grid()
    path = [(1.0, 2.02), (3.0, 2.02)]
    assert follow_path(nav, path[0], math.radians(10), path).actions[:2] == (TURN_RIGHT, MOVE_FORWARD)
    assert follow_path(nav, path[0], math.radians(-5), path).actions[0] == MOVE_FORWARD


def test_tryout_tries_left_then_right_one_increment_at_a_time():
    """Blocked straight ahead and 15 deg left (cells x >= 1.1 m, y >= 2.0 m), free 15 deg right:
    the tryout turns left and tries, then turns right twice (to -15 deg) and steps there."""
    blocked = np.zeros((80, 80), bool)
    blocked[22:31, 40:] = True
    path = [(1.0, 2.02), (3.0, 2.02)]
    result = follow_path(_open_grid(blocked), path[0], 0.0, path)
    assert result.actions[:6] == (MOVE_FORWARD, TURN_LEFT, MOVE_FORWARD, TURN_RIGHT, TURN_RIGHT, MOVE_FORWARD)
    assert np.allclose(result.positions[6], [1.0 + 0.25 * math.cos(math.radians(15)),
                                             2.02 - 0.25 * math.sin(math.radians(15))])


def test_a_follower_out_of_steps_has_not_reached_even_next_to_the_goal():
    """A wall just ahead (x >= 1.1 m) blocks every heading the tryout has; the final goal is
    0.13 m from the start, but the follower runs out of steps at the first waypoint: not reached,
    no STOP, and no more than max_steps actions (the tryout used to take all six of its headings,
    7 actions at max_steps = 3; a follower that gave up next to the goal used to count as there)."""
    blocked = np.zeros((80, 80), bool)
    blocked[22:, :] = True
    path = [(1.0, 2.02), (1.5, 2.02), (0.9, 2.1)]
    for max_steps in (1, 2, 3, 4, 8, 500):  # at 500 the old follower gave up next to the goal and "reached"
        result = follow_path(_open_grid(blocked), path[0], 0.0, path, max_steps=max_steps)
        assert not result.reached and STOP not in result.actions
        assert len(result.actions) <= max_steps - 1
        assert len(result.positions) == len(result.actions) + 1
        assert np.allclose(result.positions[-1], path[0])
    assert follow_path(_open_grid(blocked), path[0], 0.0, path, max_steps=3).actions == (MOVE_FORWARD, TURN_LEFT)
