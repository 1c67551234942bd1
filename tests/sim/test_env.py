import math

import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

from dgnav.errors import ConfigError, SceneError
from dgnav.sim.env import MOVE_FORWARD, STOP, TURN_LEFT, TURN_RIGHT, EnvConfig, NavEnv, NavTask
from dgnav.sim.world import WorldConfig
from tests.conftest import make_scene

SMALL = EnvConfig(world=WorldConfig(resolution_px=16))


@pytest.fixture
def env():
    scene = make_scene()
    e = NavEnv(scene, SMALL)
    yield e
    e.close()


def start(env, xy=(1.0, 2.0), heading=0.0, goal=None):
    task = NavTask("test_room", xy, heading, goal, episode_id="ep1")
    return env.reset(options={"episode": task})


@pytest.mark.filterwarnings("ignore:.*environment not having a spec")
def test_gymnasium_env_checker():
    e = NavEnv(make_scene(), SMALL, render_mode="rgb_array")
    check_env(e, skip_render_check=False)
    e.close()


def test_forward_and_turns(env):
    obs, info = start(env)
    assert obs["rgb"].shape == (12, 16, 16, 3)
    assert np.allclose(obs["pose"], [1.0, 2.0, 0.0])
    env.step(MOVE_FORWARD)
    assert np.allclose(env.position, [1.25, 2.0])
    env.step(TURN_LEFT)
    assert env.heading_rad == pytest.approx(math.radians(15))
    for _ in range(7):
        env.act(TURN_LEFT)
    env.act(TURN_LEFT)  # 9 x 15 = 135 deg
    env.act(TURN_RIGHT)
    assert env.heading_rad == pytest.approx(math.radians(120))
    env.act(MOVE_FORWARD)
    assert np.allclose(env.position, [1.25 + 0.25 * math.cos(math.radians(120)),
                                      2.0 + 0.25 * math.sin(math.radians(120))])
    assert env.steps == 12 and env.collisions == 0


def test_collision_stops_the_agent(env):
    start(env, xy=(5.6, 2.0), heading=0.0)  # facing the wall face at x = 5.95
    env.act(MOVE_FORWARD)  # to 5.85 would leave 0.1 m: the agent's radius, no margin
    assert np.allclose(env.position, [5.6, 2.0])
    _, _, term, trunc, info = env.step(MOVE_FORWARD)
    assert info["collided"] and info["collisions"] == 2
    assert np.allclose(env.position, [5.6, 2.0]) and not (term or trunc)
    assert len(env.trajectory) == 1


def test_stop_terminates_and_reward(env):
    start(env, goal=(4.0, 2.0))
    _, reward, term, trunc, info = env.step(MOVE_FORWARD)
    assert reward == pytest.approx(0.25)
    assert info["distance_to_goal"] == pytest.approx(2.75)
    _, _, term, trunc, _ = env.step(STOP)
    assert term and not trunc
    with pytest.raises(RuntimeError, match="reset"):
        env.act(MOVE_FORWARD)


def test_step_cap_truncates():
    e = NavEnv(make_scene(), EnvConfig(max_steps=3, world=WorldConfig(resolution_px=16)))
    start(e)
    assert e.act(TURN_LEFT) == (False, False, False)
    e.act(TURN_LEFT)
    assert e.act(TURN_LEFT) == (False, False, True)
    e.close()


def test_reset_is_deterministic_for_a_seed():
    e = NavEnv(make_scene(), SMALL)
    a, _ = e.reset(seed=3)
    b, _ = e.reset(seed=3)
    assert np.array_equal(a["pose"], b["pose"]) and np.array_equal(a["depth"], b["depth"])
    e.close()


def test_bad_episodes(env):
    with pytest.raises(SceneError, match="not navigable"):
        start(env, xy=(0.05, 2.0))
    with pytest.raises(SceneError, match="unknown scene_id"):
        env.reset(options={"episode": NavTask("nowhere", (1.0, 1.0), 0.0)})
    with pytest.raises(SceneError, match="goal"):
        start(env, goal=(0.02, 1.0))
    start(env)
    with pytest.raises(ValueError):
        env.act(7)


def test_unreachable_goal_is_rejected(split_room):
    e = NavEnv(split_room, SMALL)
    with pytest.raises(SceneError, match="not reachable"):
        e.reset(options={"episode": NavTask("test_room", (1.0, 2.0), 0.0, (5.0, 2.0))})
    with pytest.raises(RuntimeError, match="reset"):
        NavEnv(split_room, SMALL).render()
    e.close()


def test_config_validation():
    with pytest.raises(ConfigError, match="forward_step_m"):
        EnvConfig(forward_step_m=0)
    assert EnvConfig(world=WorldConfig(agent_radius_m=0.2)).agent_radius_m == 0.2
    with pytest.raises(ConfigError, match="max_steps"):
        EnvConfig(max_steps=0)


def test_the_panorama_cache_returns_a_seen_pose_without_rendering_it_again():
    cached, plain = NavEnv(make_scene(), SMALL, panorama_cache=2), NavEnv(make_scene(), SMALL)
    try:
        poses = [((1.0, 2.0), 0.0), ((1.0, 2.0), 0.5), ((1.0, 2.0), 0.0), ((1.25, 2.0), 0.0), ((1.0, 2.5), 0.0),
                 ((1.0, 2.0), 0.0)]
        for xy, heading in poses:
            a, _ = start(cached, xy, heading)
            b, _ = start(plain, xy, heading)
            assert a.keys() == b.keys() and all(np.array_equal(a[k], b[k]) for k in a)
            a["rgb"][:] = 0  # a copy: the cached panorama is untouched
        # the third pose is the first again; the last was evicted (two kept) and is rendered anew
        assert cached.panoramas_rendered == 5 and plain.panoramas_rendered == 6
    finally:
        cached.close()
        plain.close()
    with pytest.raises(ConfigError, match="panorama_cache"):
        NavEnv(make_scene(), SMALL, panorama_cache=-1)


def test_begin_is_reset_without_the_info_and_its_field(room_with_wall):
    """begin starts the episode as reset does (same observation and state) without marching the
    goal's distance field, which only reset's info asks for."""
    a, b = NavEnv(room_with_wall, SMALL), NavEnv(room_with_wall, SMALL)
    task = NavTask(room_with_wall.scene_id, (1.0, 1.0), 0.3, (5.0, 1.0), episode_id="behind the wall")
    obs_a, info = a.reset(options={"episode": task})
    obs_b = b.begin(task)
    assert all(np.array_equal(obs_a[k], obs_b[k]) for k in obs_a)
    assert (b.task, b.steps, b.done) == (a.task, 0, False) and np.array_equal(a.trajectory, b.trajectory)
    assert a.navmesh()._fields and not b.navmesh()._fields  # the wall hides the goal: reset's info marched
    assert math.isfinite(info["distance_to_goal"]) and info["distance_to_goal"] > 4.0
    a.close()
    b.close()


def test_a_start_heading_is_wrapped_into_the_pose_space(env):
    """Heading 4.0 rad is -2.283 rad in (-pi, pi]; the observed pose stays in observation_space."""
    obs, _ = start(env, heading=4.0)
    assert env.heading_rad == pytest.approx(4.0 - 2 * math.pi)
    assert obs["pose"][2] == pytest.approx(4.0 - 2 * math.pi, abs=1e-6)
    assert env.observation_space["pose"].contains(obs["pose"])


def test_action_4_is_refused_and_stop_on_the_last_step_terminates():
    e = NavEnv(make_scene(), EnvConfig(max_steps=2, world=WorldConfig(resolution_px=16)))
    start(e)
    with pytest.raises(ValueError, match="0..3"):
        e.act(4)
    assert e.act(TURN_LEFT) == (False, False, False)
    assert e.act(STOP) == (False, True, False)  # step 2 of 2 is a STOP: terminated, not truncated
    e.close()


def test_turn_angle_bounds():
    with pytest.raises(ConfigError, match="turn_angle_deg"):
        EnvConfig(turn_angle_deg=0.0)
    assert EnvConfig(turn_angle_deg=180.0).turn_angle_deg == 180.0


def test_the_panorama_cache_evicts_the_least_recently_used_pose():
    """Cache of 2, poses A, B, A, C, A: the hit on A makes B the oldest, so C evicts B and the last
    A is a hit again: 3 renders (evicting the oldest-inserted instead, A, would make it 4)."""
    e = NavEnv(make_scene(), SMALL, panorama_cache=2)
    try:
        for xy in ((1.0, 2.0), (1.5, 2.0), (1.0, 2.0), (2.0, 2.0), (1.0, 2.0)):
            start(e, xy)
        assert e.panoramas_rendered == 3
    finally:
        e.close()
