import math

import numpy as np

from dgnav.train.view_encoder import _multilabel, average_precision


def test_average_precision_of_known_rankings():
    # positives ranked 1st and 3rd: precisions 1/1 and 2/3
    assert math.isclose(average_precision(np.array([0.9, 0.8, 0.7, 0.6]), np.array([1, 0, 1, 0])), (1 + 2 / 3) / 2)
    assert average_precision(np.array([0.1, 0.9]), np.array([1, 0])) == 0.5  # the positive ranked last
    assert average_precision(np.array([0.3, 0.2]), np.array([1, 1])) == 1.0
    assert math.isnan(average_precision(np.array([0.3, 0.2]), np.array([0, 0])))


def test_multilabel_metrics_leave_unseen_labels_out_of_the_map():
    logits = np.array([[2.0, -1.0], [-1.0, -2.0], [1.0, 3.0]])  # label 1: no view shows it
    true = np.array([[1, 0], [0, 0], [0, 0]], bool)
    m = _multilabel(logits, true, "categories")
    assert m["categories_map"] == 1.0 and math.isclose(m["categories_map_chance"], 1 / 3)
    assert math.isclose(m["categories_label_acc"], 4 / 6)  # view 3 wrongly predicted positive twice
    assert math.isclose(m["categories_f1"], 2 * 1 / (3 + 1)) and math.isclose(m["categories_exact"], 2 / 3)
