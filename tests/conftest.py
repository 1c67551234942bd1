"""Hand-built scenes with known answers."""

from __future__ import annotations

from functools import lru_cache

import pytest

from dgnav.sim.scene_spec import Part, Rect, Room, SceneObject, SceneSpec, WallSlab

GREY = (0.5, 0.5, 0.5)


def make_scene(width=6.0, depth=4.0, walls=(), objects=(), doors=(), scene_id="test_room") -> SceneSpec:
    """A single room ``width`` x ``depth`` with 0.05 m thick outer walls inside its bounds,
    plus extra wall rectangles ``walls`` (Rects) and objects."""
    t = 0.05
    outer = [Rect(0, 0, width, t), Rect(0, depth - t, width, depth), Rect(0, 0, t, depth),
             Rect(width - t, 0, width, depth)]
    slabs = tuple(WallSlab(r, 0.0, 2.6, GREY, 0) for r in list(outer) + list(walls))
    room = Room(0, "living room", Rect(0, 0, width, depth), GREY, GREY)
    return SceneSpec(scene_id, 0, 0, 1, width, depth, 2.6, 0.1, (room,), slabs, tuple(doors),
                     tuple(objects), ())


def make_box_object(object_id, xy, half=(0.3, 0.3, 0.5), category="cabinet", yaw=0.0) -> SceneObject:
    part = Part("box", (0.0, 0.0, half[2]), half, (0.8, 0.1, 0.1))
    return SceneObject(object_id, category, "red", xy, yaw, 0, (part,))


@pytest.fixture
def empty_room():
    return make_scene()


@pytest.fixture
def room_with_wall():
    # A wall across x = 3.0 from y = 0 to y = 3.0, leaving a 1 m gap at the top.
    return make_scene(walls=[Rect(2.95, 0.0, 3.05, 3.0)])


@pytest.fixture
def split_room():
    # A wall across the whole room: the two halves cannot reach each other.
    return make_scene(walls=[Rect(2.95, 0.0, 3.05, 4.0)])


@lru_cache(maxsize=8)
def built_house(seed: int):
    """(SceneSpec, NavMesh, NavGraph) of a generated house, built once per test session."""
    from dgnav.sim.floorplan import generate_house
    from dgnav.sim.navgraph import build_navgraph
    from dgnav.sim.navmesh import NavMesh

    spec = generate_house(seed)
    nav = NavMesh.from_scene(spec)
    return spec, nav, build_navgraph(spec, nav)


@pytest.fixture(scope="session")
def smoke_benchmark(tmp_path_factory):
    """(folder, manifest) of the smoke-profile benchmark, built once per test session."""
    from dgnav.data.benchmark import BenchmarkConfig, build_benchmark

    out = tmp_path_factory.mktemp("bench")
    return out, build_benchmark(BenchmarkConfig.for_profile("smoke"), out, workers=2, progress=False)
