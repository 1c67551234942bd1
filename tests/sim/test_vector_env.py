import os
import signal

import numpy as np
import pytest

from dgnav.errors import DgnavError
from dgnav.sim.env import MOVE_FORWARD, EnvConfig, NavTask
from dgnav.sim.vector_env import VectorNavEnv
from dgnav.sim.world import WorldConfig
from tests.conftest import make_scene

SMALL = EnvConfig(world=WorldConfig(resolution_px=8))


@pytest.fixture(scope="module")
def venv():
    scene = make_scene()
    with VectorNavEnv({scene.scene_id: scene}, 2, SMALL) as v:
        yield v


def test_parallel_reset_act_observe(venv):
    tasks = [NavTask("test_room", (1.0, 2.0), 0.0), NavTask("test_room", (2.0, 1.0), np.pi / 2)]
    out = venv.call_all("reset", tasks)
    assert [o[0]["depth"].shape for o in out] == [(12, 8, 8)] * 2
    venv.act(0, MOVE_FORWARD)
    assert np.allclose(venv.state(0)["position"], [1.25, 2.0])
    assert np.allclose(venv.state(1)["position"], [2.0, 1.0])
    assert venv.observe(1)["rgb"].shape == (12, 8, 8, 3)


def test_worker_errors_carry_the_worker_traceback(venv):
    venv.reset(0, NavTask("test_room", (1.0, 2.0), 0.0))
    with pytest.raises(DgnavError, match=r"worker 0 failed:(.|\n)*ValueError: NavEnv action must be 0..3"):
        venv.act(0, 7)
    assert venv.state(0)["steps"] == 0  # the worker survives its error


def test_a_dead_worker_is_reported_with_its_exit_code():
    scene = make_scene()
    v = VectorNavEnv({scene.scene_id: scene}, 1, SMALL)
    os.kill(v._procs[0].pid, signal.SIGKILL)
    v._procs[0].join()
    with pytest.raises(DgnavError, match="worker 0 .* died with exit code -9"):
        v.state(0)
    v.close()
