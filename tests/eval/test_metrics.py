import math
from types import SimpleNamespace

import numpy as np
import pytest

from dgnav.eval import metrics


def line(xs):
    return np.stack([np.asarray(xs, float), np.zeros(len(xs))], axis=1)


def euclid(a, b):
    return float(np.linalg.norm(np.asarray(a) - np.asarray(b)))


def test_path_length():
    assert metrics.path_length([[0, 0], [3, 4], [3, 5]]) == pytest.approx(6.0)
    assert metrics.path_length([[1, 1]]) == 0.0


def test_dtw_identical_and_by_hand():
    ref = line([0, 1, 2])
    assert metrics.dtw(ref, ref) == 0.0
    # pred (0), (2) vs ref (0), (1), (2): best alignment p0-r0, p1-r1, p1-r2 costs 0 + 1 + 0.
    assert metrics.dtw(line([0, 2]), ref) == pytest.approx(1.0)


def test_exact_dtw_beats_greedy_alignment():
    # Cost |p_i - r_j| for p = (2, 3, 4), r = (5, 0, 0) on a line:
    #   p0: 3 2 2 / p1: 2 3 3 / p2: 1 4 4.
    # Exact DP: D00=3, D01=5, D02=7, D10=5, D11=6, D12=8, D20=6, D21=9, D22=10.
    # A greedy walk takes the cheapest next cell: (0,0) 3 -> (1,0) 2 -> (2,0) 1 -> (2,1) 4
    # -> (2,2) 4, total 14. The exact value is 10.
    pred, ref = line([2, 3, 4]), line([5, 0, 0])
    assert metrics.dtw(pred, ref) == pytest.approx(10.0)
    assert metrics.ndtw(pred, ref) == pytest.approx(math.exp(-10.0 / 9.0))


def test_dtw_matches_brute_force_on_small_cases():
    rng = np.random.default_rng(0)
    for _ in range(20):
        p, r = rng.normal(size=(3, 2)), rng.normal(size=(4, 2))
        c = np.linalg.norm(p[:, None] - r[None], axis=-1)

        def best(i, j, c=c):
            if i == 0 and j == 0:
                return c[0, 0]
            options = []
            if i > 0:
                options.append(best(i - 1, j, c))
            if j > 0:
                options.append(best(i, j - 1, c))
            if i > 0 and j > 0:
                options.append(best(i - 1, j - 1, c))
            return c[i, j] + min(options)

        assert metrics.dtw(p, r) == pytest.approx(best(2, 3))


def test_spl_and_sdtw():
    assert metrics.spl(True, 10.0, 12.5) == pytest.approx(0.8)
    assert metrics.spl(True, 10.0, 9.0) == pytest.approx(1.0)
    assert metrics.spl(False, 10.0, 10.0) == 0.0
    ref = line([0, 1, 2])
    assert metrics.sdtw(ref, ref, True) == pytest.approx(1.0)
    assert metrics.sdtw(ref, ref, False) == 0.0


def test_episode_metrics_by_hand():
    episode = SimpleNamespace(goal_xy=(10.0, 0.0), reference_path_xy=line([0, 5, 10]), geodesic_distance_m=10.0)
    # Walks to x = 8 with a turn in place (duplicate point), then stops: NE 2 m -> success.
    traj = line([0, 2, 4, 4, 6, 8])
    m = metrics.episode_metrics(traj, True, episode, euclid)
    assert m["TL"] == pytest.approx(8.0)
    assert m["NE"] == pytest.approx(2.0)
    assert m["SR"] == 1.0 and m["OSR"] == 1.0
    assert m["SPL"] == pytest.approx(1.0)  # TL 8 < g 10
    # The duplicate is dropped; costs |p - r| for p = (0, 2, 4, 6, 8), r = (0, 5, 10):
    # rows (0 5 10) (2 3 8) (4 1 6) (6 1 4) (8 3 2); best alignment p0-r0, p1-r0, p2-r1, p3-r1,
    # p4-r2 costs 0 + 2 + 1 + 1 + 2 = 6.
    assert metrics.dtw(line([0, 2, 4, 6, 8]), line([0, 5, 10])) == pytest.approx(6.0)
    assert m["nDTW"] == pytest.approx(math.exp(-6.0 / 9.0))
    assert m["SDTW"] == pytest.approx(m["nDTW"])
    # Without STOP: no success, but the oracle still counts.
    m2 = metrics.episode_metrics(traj, False, episode, euclid)
    assert m2["SR"] == 0.0 and m2["SPL"] == 0.0 and m2["SDTW"] == 0.0 and m2["OSR"] == 1.0
    # Passing the goal and stopping far away: oracle success only.
    m3 = metrics.episode_metrics(line([0, 5, 10, 15, 20]), True, episode, euclid)
    assert m3["SR"] == 0.0 and m3["OSR"] == 1.0 and m3["NE"] == pytest.approx(10.0)
    assert m3["TL"] == pytest.approx(20.0)



def test_osr_scores_every_point_with_the_geodesic_ne_uses():
    """A wall makes every geodesic 2 m longer than the straight line: (8, 0) is 2 m from the goal as the
    crow flies but 4 m along the floor, so it is no oracle success."""
    from dgnav.eval.metrics import episode_metrics

    class Ep:
        goal_xy = (10.0, 0.0)
        reference_path_xy = np.array([[0.0, 0.0], [10.0, 0.0]])
        geodesic_distance_m = 10.0

    traj = np.array([[0.0, 0.0], [8.0, 0.0], [6.0, 0.0]])
    euclid = lambda a, b: float(np.linalg.norm(np.asarray(a) - np.asarray(b)))  # noqa: E731
    detour = lambda a, b: euclid(a, b) + 2.0  # noqa: E731
    m = episode_metrics(traj, True, Ep(), detour)
    assert m["NE"] == 6.0 and m["SR"] == 0.0 and m["OSR"] == 0.0
    assert episode_metrics(traj, True, Ep(), euclid)["OSR"] == 1.0


@pytest.mark.parametrize("shape", [(4, 3), (8,), (0, 2)])
def test_episode_metrics_refuses_anything_but_floor_positions(shape):
    from dgnav.eval.metrics import episode_metrics

    class Ep:
        goal_xy, reference_path_xy, geodesic_distance_m = (1.0, 0.0), np.zeros((2, 2)), 1.0

    with pytest.raises(ValueError, match=r"floor positions \(K >= 1, 2\), got shape"):
        episode_metrics(np.zeros(shape), True, Ep(), lambda a, b: 0.0)


def test_osr_queries_only_points_within_the_success_distance_in_a_straight_line():
    """No geodesic is shorter than the straight line: a point over d_s away as the crow flies is never asked."""
    from dgnav.eval.metrics import episode_metrics

    class Ep:
        goal_xy = (10.0, 0.0)
        reference_path_xy = np.array([[0.0, 0.0], [10.0, 0.0]])
        geodesic_distance_m = 10.0

    asked = []

    def oracle(a, b):
        asked.append(tuple(a))
        return float(np.linalg.norm(np.asarray(a) - np.asarray(b)))

    traj = np.array([[0.0, 0.0], [5.0, 0.0], [7.5, 0.0], [9.0, 0.0], [6.0, 0.0]])
    m = episode_metrics(traj, False, Ep(), oracle)
    assert m["OSR"] == 1.0 and m["SR"] == 0.0
    assert asked == [(6.0, 0.0), (7.5, 0.0), (9.0, 0.0)]  # NE's final point, then the two within 3 m


def test_stopping_exactly_at_the_success_distance_is_success_and_oracle_success():
    # 4-point walk -3 -> 0 towards a goal at x = 3: NE = 3.0 = d_s exactly; the doc says NE <= d_s.
    ep = SimpleNamespace(goal_xy=(3.0, 0.0), reference_path_xy=line([-3, 3]), geodesic_distance_m=6.0)
    m = metrics.episode_metrics(line([-3, -2, -1, 0]), True, ep, euclid)
    assert m["NE"] == 3.0 and m["SR"] == 1.0 and m["OSR"] == 1.0
    assert m["SPL"] == pytest.approx(1.0)  # TL 3 < g 6


def test_sdtw_is_zero_when_stop_is_called_far_from_the_goal():
    ep = SimpleNamespace(goal_xy=(10.0, 0.0), reference_path_xy=line([0, 5, 10]), geodesic_distance_m=10.0)
    m = metrics.episode_metrics(line([0, 5, 10, 20]), True, ep, euclid)  # stops 10 m past the goal
    assert m["SR"] == 0.0 and m["nDTW"] > 0.1
    assert m["SDTW"] == 0.0


def test_dense_reference_is_deduped_so_its_length_counts_places():
    # reference_xy with turns in place (0, 0, 5, 5, 10) is the places (0, 5, 10): |R| = 3 and, as in
    # test_episode_metrics_by_hand, DTW((0,2,4,6,8), (0,5,10)) = 6 -> nDTW = exp(-6 / 9).
    ep = SimpleNamespace(goal_xy=(10.0, 0.0), reference_path_xy=line([0, 10]), geodesic_distance_m=10.0)
    m = metrics.episode_metrics(line([0, 2, 4, 6, 8]), True, ep, euclid, reference_xy=line([0, 0, 5, 5, 10]))
    assert m["nDTW"] == pytest.approx(math.exp(-6.0 / 9.0))


def test_the_start_counts_for_oracle_success():
    # Start 2 m from the goal, then walk away and stop 11 m off: only the start is within d_s.
    ep = SimpleNamespace(goal_xy=(2.0, 0.0), reference_path_xy=line([0, 2]), geodesic_distance_m=2.0)
    m = metrics.episode_metrics(line([0, -3, -6, -9]), True, ep, euclid)
    assert m["NE"] == 11.0 and m["SR"] == 0.0 and m["OSR"] == 1.0
