import numpy as np
import pytest

from dgnav.agent.controller import Controller, ControllerConfig
from dgnav.errors import ConfigError
from dgnav.mapping.topo_graph import TopoGraph
from dgnav.sim.env import EnvConfig, NavEnv, NavTask
from dgnav.sim.world import WorldConfig
from tests.conftest import make_box_object, make_scene

SMALL = WorldConfig(resolution_px=8)


def make_env(scene, xy, heading=0.0, max_steps=500):
    env = NavEnv(scene, EnvConfig(max_steps=max_steps, world=SMALL))
    env.reset(options={"episode": NavTask(scene.scene_id, xy, heading)})
    return env


def test_reaches_a_ghost_in_an_empty_room():
    env = make_env(make_scene(), (1.0, 2.0))
    graph = TopoGraph()
    c = graph.add_visited(env.position)
    graph.update(c, [[3.5, 2.5]], gamma_m=0.5)
    ctl = Controller(env)
    front, result = ctl.execute_ghost(graph, c, 0, render=True)
    assert front == 0
    assert result.reached and result.collisions == 0
    assert np.linalg.norm(env.position - [3.5, 2.5]) <= 0.25
    assert result.actions == env.steps > 0
    assert result.observation["depth"].shape == (12, 8, 8)
    new = graph.consume_ghost(0, env.position, came_from=front)
    assert graph.num_ghosts == 0 and (0, new) in graph.edges


def test_follows_the_node_path_to_the_best_front():
    # Visited 0 -> 1 -> 2 along y = 2; the ghost was seen from node 2 only, behind a wall
    # that blocks the straight line from node 0.
    scene = make_scene(walls=[_rect(2.95, 0.0, 3.05, 3.0)])
    env = make_env(scene, (1.0, 1.0))
    graph = TopoGraph()
    a = graph.add_visited([1.0, 1.0])
    b = graph.add_visited([2.0, 3.5], link_to=a)
    c = graph.add_visited([3.5, 3.5], link_to=b)
    graph.update(c, [[4.0, 1.0]], gamma_m=0.5)
    ctl = Controller(env)
    front, result = ctl.execute_ghost(graph, a, 0, render=False)
    assert front == c and result.reached and result.observation is None
    assert np.linalg.norm(env.position - [4.0, 1.0]) <= 0.25
    assert max(p[1] for p in env.trajectory) > 3.0  # went round through the gap, not through the wall


def _rect(*v):
    from dgnav.sim.scene_spec import Rect

    return Rect(*v)


def test_tryout_recovers_from_an_obstacle():
    # A box right on the straight line: the first forward steps collide, tryout steps round it.
    scene = make_scene(objects=[make_box_object(0, (3.0, 2.0), half=(0.2, 0.2, 0.5))])
    env = make_env(scene, (1.8, 2.0))
    ctl = Controller(env, rng=np.random.default_rng(3))
    result = ctl.go_to([[4.2, 2.0]], render=False)
    assert result.reached
    assert result.collisions >= 1
    assert np.linalg.norm(env.position - [4.2, 2.0]) <= 0.25


def test_gives_up_in_a_dead_end_and_respects_the_step_cap():
    # Walled into a 0.8 m box: the target outside cannot be reached.
    walls = [_rect(1.5, 1.5, 2.5, 1.6), _rect(1.5, 2.4, 2.5, 2.5), _rect(1.5, 1.5, 1.6, 2.5), _rect(2.4, 1.5, 2.5, 2.5)]
    env = make_env(make_scene(walls=walls), (2.0, 2.0), max_steps=40)
    result = Controller(env).go_to([[5.0, 2.0]], render=False)
    assert not result.reached
    assert env.steps <= 40
    assert np.all(np.abs(env.position - [2.0, 2.0]) <= 0.3)  # still inside the box


def test_a_stalled_walk_gives_up_long_before_the_step_cap():
    walls = [_rect(1.5, 1.5, 2.5, 1.6), _rect(1.5, 2.4, 2.5, 2.5), _rect(1.5, 1.5, 1.6, 2.5), _rect(2.4, 1.5, 2.5, 2.5)]
    env = make_env(make_scene(walls=walls), (2.0, 2.0), max_steps=2000)
    result = Controller(env, ControllerConfig(stall_actions=60)).go_to([[5.0, 2.0]], render=False)
    assert not result.reached and not env.done
    assert env.steps <= 60 + 2 * 6 * 3  # the stall budget plus at most one tryout in progress


def test_a_failed_walk_links_the_new_node_to_where_the_agent_got_not_to_the_front():
    # Walled into a box at node a; node b and the ghost seen from it lie outside. The walk to b
    # fails at once, so the position reached (inside the box) must link to a, not to the front b.
    walls = [_rect(1.5, 1.5, 2.5, 1.6), _rect(1.5, 2.4, 2.5, 2.5), _rect(1.5, 1.5, 1.6, 2.5), _rect(2.4, 1.5, 2.5, 2.5)]
    env = make_env(make_scene(walls=walls), (2.0, 2.0), max_steps=2000)
    graph = TopoGraph()
    a = graph.add_visited([2.0, 2.0])
    b = graph.add_visited([4.0, 2.0], link_to=a)
    graph.update(b, [[5.0, 2.0]], gamma_m=0.5)
    link, result = Controller(env, ControllerConfig(stall_actions=60)).execute_ghost(graph, a, 0, render=False)
    assert not result.reached and link == a
    new = graph.consume_ghost(0, env.position, came_from=link)
    assert (a, new) in graph.edges and (b, new) not in graph.edges and (new, b) not in graph.edges


def test_go_to_node_and_stop_calls_stop():
    env = make_env(make_scene(), (1.0, 2.0))
    graph = TopoGraph()
    a = graph.add_visited([1.0, 2.0])
    b = graph.add_visited([2.5, 2.0], link_to=a)
    assert Controller(env).go_to_node_and_stop(graph, a, b)
    assert env.done and np.linalg.norm(env.position - [2.5, 2.0]) <= 0.25


def test_config_validation():
    with pytest.raises(ConfigError, match="node_reach_m"):
        ControllerConfig(node_reach_m=0)


def test_the_best_front_counts_the_walk_to_it():
    """Ghost at (3.5, 3) seen from b (3 m of graph away, 1.12 m from the ghost: 4.12) and from c (1 m
    away, 2.5 m from the ghost: 3.5): the front is c, though b is nearer the ghost."""
    env = make_env(make_scene(), (1.0, 2.0))
    graph = TopoGraph()
    a = graph.add_visited([1.0, 2.0])
    b = graph.add_visited([4.0, 2.0], link_to=a)
    c = graph.add_visited([1.0, 3.0], link_to=a)
    graph.update(b, [[3.5, 3.0]], gamma_m=0.5)
    graph.update(c, [[3.5, 3.0]], gamma_m=0.5)
    assert graph.ghosts[0].fronts == [b, c]
    assert Controller(env).best_front(graph, a, 0) == c


def test_a_bearing_off_by_more_than_half_a_turn_is_turned_first():
    """10 deg off (more than 7.5, half of a 15 deg turn): the first action turns left, it does not step."""
    env = make_env(make_scene(), (1.0, 2.0))
    target = [1.0 + 2.0 * np.cos(np.radians(10.0)), 2.0 + 2.0 * np.sin(np.radians(10.0))]
    result = Controller(env, ControllerConfig(max_actions_per_target=1)).go_to([target], render=False)
    assert not result.reached and result.actions == 1
    assert np.allclose(env.position, [1.0, 2.0]) and env.heading_rad == pytest.approx(np.radians(15.0))


def test_the_last_target_is_reached_within_one_forward_step():
    """Target 1.28 m ahead: after four steps it is 0.28 m away, within node_reach_m (0.3) but not one
    forward step (0.25), so a fifth step is taken."""
    env = make_env(make_scene(), (1.0, 2.0))
    result = Controller(env).go_to([[2.28, 2.0]], render=False)
    assert result.reached and result.actions == 5 and np.allclose(env.position, [2.25, 2.0])


def test_config_counts_must_be_positive():
    for kw in ({"tryout_offsets": 0}, {"max_actions_per_target": 0}, {"stall_actions": 0}):
        with pytest.raises(ConfigError):
            ControllerConfig(**kw)
