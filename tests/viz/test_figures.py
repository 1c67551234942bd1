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


def test_open3d_top_view_is_registered_to_metres(tmp_path):
    """A red pillar rendered by Open3D lands where its world position says on the metre axes."""
    o3d = pytest.importorskip("open3d")
    from dgnav.viz.scene3d import TopView, render_top_view

    spec = generate_house(2)
    view = TopView.of(spec, 320)
    x, y = spec.width_m * 0.3, spec.depth_m * 0.7
    pillar = o3d.geometry.TriangleMesh.create_box(0.6, 0.6, 0.1)
    pillar.translate((x - 0.3, y - 0.3, 0.0))
    pillar.paint_uniform_color([1.0, 0.0, 0.0])
    img = render_top_view([pillar], view)
    red = (img[..., 0] > 0.5) & (img[..., 1] < 0.2) & (img[..., 2] < 0.2)
    rows, cols = np.nonzero(red)
    x0, x1, y0, y1 = view.extent()
    px = x0 + (cols.mean() + 0.5) / img.shape[1] * (x1 - x0)
    py = y1 - (rows.mean() + 0.5) / img.shape[0] * (y1 - y0)
    assert abs(px - x) < 0.1 and abs(py - y) < 0.1


def test_graph_on_house_figure(tmp_path):
    pytest.importorskip("open3d")
    from matplotlib.figure import Figure

    from dgnav.viz.scene3d import TopView, draw_graph_on_house

    spec = generate_house(3)
    snap = {"visited": [[2.0, 2.0], [3.5, 2.5]], "edges": [[0, 1]], "current": 1,
            "ghosts": [{"id": 0, "position": [5.0, 3.0], "fronts": [1]},
                       {"id": 1, "position": [3.5, 4.5], "fronts": [1]}]}
    bias = np.zeros((4, 4))
    bias[1, 2], bias[1, 3] = 0.5, -0.3
    ax = Figure(figsize=(7, 6)).subplots()
    draw_graph_on_house(ax, spec, snap, TopView.of(spec, 320), trajectory=[[2, 2], [3.5, 2.5]],
                        reference=[[2, 2], [5, 3]], edge_bias=bias, title="t")
    labels = [t.get_text() for t in ax.get_legend().get_texts()]
    assert "visited (2)" in labels and "ghost (2)" in labels and ax.get_xlabel() == "x (m)"
    ax.figure.savefig(tmp_path / "graph.png", dpi=80)
    assert_not_blank(tmp_path / "graph.png")
