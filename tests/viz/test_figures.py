import numpy as np
import pytest
from matplotlib.image import imread

from dgnav.sim.floorplan import generate_house
from dgnav.sim.navgraph import build_navgraph
from dgnav.sim.navmesh import NavMesh
from dgnav.sim.world import World, WorldConfig
from dgnav.viz.panorama import save_panorama_png
from dgnav.viz.topdown import save_house_png


def assert_not_blank(path):
    img = imread(path)
    assert img.ndim == 3 and img.shape[0] > 100 and img.shape[1] > 100
    assert img[..., :3].std() > 0.05


def test_top_down_and_panorama_pngs(tmp_path):
    spec = generate_house(2)
    navmesh = NavMesh.from_scene(spec)
    save_house_png(spec, tmp_path / "house.png", navgraph=build_navgraph(spec, navmesh), navmesh=navmesh)
    assert_not_blank(tmp_path / "house.png")
    with World(spec, WorldConfig(resolution_px=32)) as world:
        views = world.render_panorama(navmesh.sample_navigable(np.random.default_rng(0))[0], 0.0)
    save_panorama_png(views, tmp_path / "pano.png")
    assert_not_blank(tmp_path / "pano.png")


def test_open3d_renders_headless():
    """The recipe in environment.md: legacy Visualizer(visible=False) over Mesa EGL."""
    o3d = pytest.importorskip("open3d")
    vis = o3d.visualization.Visualizer()
    assert vis.create_window(visible=False, width=128, height=128)
    box = o3d.geometry.TriangleMesh.create_box(1.0, 1.0, 1.0)
    box.paint_uniform_color([0.9, 0.1, 0.1])
    box.compute_vertex_normals()
    vis.add_geometry(box)
    vis.poll_events()
    vis.update_renderer()
    img = np.asarray(vis.capture_screen_float_buffer(do_render=True))
    vis.destroy_window()
    assert img.shape == (128, 128, 3)
    red = (img[..., 0] > 0.4) & (img[..., 1] < 0.3)
    assert red.mean() > 0.02  # the box is visible, not a blank frame
