"""Corridor lattice, corridor choice and junction placement on hand-worked inputs."""

import numpy as np
import pytest

from dgnav.sim.corridors import choose_corridors, junctions, lattice_lines, quantise
from dgnav.sim.floorplan import HouseConfig


def test_quantise_rounds_to_the_nearest_5_cm_not_down():
    assert quantise(0.149) == 0.15  # 2.98 steps -> 3, not truncated to 2
    assert quantise(1.274) == 1.25 and quantise(1.276) == 1.3
    assert quantise(-0.04) == -0.05
    assert quantise(7.96, 0.1) == 8.0


@pytest.mark.parametrize("length_m", [8.0, 8.5, 12.6, 17.0, 23.3, 30.0])
def test_lattice_cells_are_never_smaller_than_min_cell(length_m):
    """Every cell between consecutive lines (and the outer walls) is >= min_cell_m (4.2 m by
    default), whatever the jitter: a room must fit between two corridors."""
    cfg = HouseConfig()
    for seed in range(60):
        lines = lattice_lines(np.random.default_rng(seed), length_m, cfg)
        edges = np.array([0.0] + lines + [length_m])
        assert np.all(np.diff(edges) >= cfg.min_cell_m - 1e-9), (seed, lines)


def test_a_corridor_network_has_at_least_two_pieces_even_without_random_stubs():
    """One interior node (6, 6) in a 12 x 12 house: no inner edge, four stubs to the walls. With
    p_stub = 0 the network still gets two corridor pieces, and so does a network of one inner edge."""
    cfg = HouseConfig(p_stub=0.0)
    xs = ys = [0.0, 6.0, 12.0]
    for seed in range(5):
        chosen = choose_corridors(np.random.default_rng(seed), xs, ys, cfg)
        assert len(chosen) == 2
        assert all((6.0, 6.0) in edge for edge in chosen)
    # Two interior nodes (6, 6), (12, 6): the inner edge joins them, and one stub is added to it.
    for seed in range(5):
        chosen = choose_corridors(np.random.default_rng(seed), [0.0, 6.0, 12.0, 18.0], ys, cfg)
        assert len(chosen) == 2 and ((6.0, 6.0), (12.0, 6.0)) in chosen


def test_an_l_junction_sits_a_quarter_corridor_into_the_turn():
    """Corridors from (5, 5) up and right turn at an L; with c = 1.6 m the junction is at
    (5 + 0.4, 5 + 0.4); turning down and left from (5, 5) it is at (4.6, 4.6)."""
    up_right = [((5.0, 5.0), (5.0, 10.0)), ((5.0, 5.0), (10.0, 5.0))]
    assert [(j.position, j.kind) for j in junctions(up_right, 1.6)] == [((5.4, 5.4), "L")]
    down_left = [((5.0, 0.0), (5.0, 5.0)), ((0.0, 5.0), (5.0, 5.0))]
    assert [(j.position, j.kind) for j in junctions(down_left, 1.6)] == [((4.6, 4.6), "L")]


def test_straight_corridor_through_a_node_is_no_junction_but_a_branch_makes_a_t():
    straight = [((5.0, 0.0), (5.0, 5.0)), ((5.0, 5.0), (5.0, 10.0))]
    assert junctions(straight, 1.6) == []
    tee = straight + [((5.0, 5.0), (10.0, 5.0))]
    assert [(j.position, j.kind) for j in junctions(tee, 1.6)] == [((5.0, 5.0), "T")]
    cross = tee + [((0.0, 5.0), (5.0, 5.0))]
    assert [(j.position, j.kind) for j in junctions(cross, 1.6)] == [((5.0, 5.0), "X")]
