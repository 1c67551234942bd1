import numpy as np
import pytest

from dgnav.data.follower import follow_path
from dgnav.sim.env import STOP, EnvConfig, NavEnv, NavTask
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
