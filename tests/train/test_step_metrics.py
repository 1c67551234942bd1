import pytest
import torch
from torch import nn

from dgnav.train.step_metrics import evaluate_alignment, evaluate_matching
from dgnav.train.step_samples import StepSamples
from tests.train.test_planner_training import rollouts, words  # noqa: F401 (rollouts is a fixture)


class FixedMatcher(nn.Module):
    """Scores candidate n of every route as ``scores[n]`` (C = 4: own, swap, two others)."""

    def __init__(self, scores):
        super().__init__()
        self.scores = torch.tensor(scores, dtype=torch.float32)

    def forward(self, x):
        return {"match_logits": self.scores.repeat(x.node_type.shape[0] // len(self.scores))}


@pytest.mark.parametrize("scores, want", [
    ([3.0, 2.0, 1.0, 0.0], {"match_accuracy": 1.0, "match_side_accuracy": 1.0, "match_other_accuracy": 1.0}),
    ([1.0, 2.0, 0.0, 0.5], {"match_accuracy": 0.0, "match_side_accuracy": 0.0, "match_other_accuracy": 1.0}),
    ([1.0, 0.0, 2.0, 0.5], {"match_accuracy": 0.0, "match_side_accuracy": 1.0, "match_other_accuracy": 0.0}),
])
def test_matching_accuracies_count_the_own_instruction_against_each_kind_of_candidate(rollouts, scores, want):  # noqa: F811
    data, _ = rollouts
    model = FixedMatcher(scores).train()
    assert evaluate_matching(model, StepSamples(data, words(), mirror=True)) == want
    assert model.training  # left as it was


class FixedAligner(nn.Module):
    """Alignment logits = ``scores`` (R, R) for a batch of R routes."""

    aligner = True

    def __init__(self, scores):
        super().__init__()
        self.scores = torch.tensor(scores, dtype=torch.float32)

    def alignment_logits(self, x):
        return self.scores[:x.node_type.shape[0], :x.node_type.shape[0]]


def test_alignment_accuracy_counts_routes_whose_own_instruction_wins(rollouts):  # noqa: F811
    data, _ = rollouts
    samples = StepSamples(data, words())
    assert evaluate_alignment(FixedAligner(torch.eye(4).tolist()), samples) == {"align_accuracy": 1.0}
    scores = [[1.0, 0.0, 0.0, 0.0], [2.0, 1.0, 0.0, 0.0], [0.0, 0.0, 1.0, 0.0], [0.0, 0.0, 3.0, 1.0]]
    model = FixedAligner(scores).train()  # routes 1 and 3 score another instruction higher
    assert evaluate_alignment(model, samples) == {"align_accuracy": 0.5}
    assert model.training
    # two rollouts of one path are not each other's negatives
    shared = [{**r, "trajectory_id": "p"} for r in data]
    assert evaluate_alignment(model, StepSamples(shared, words())) == {"align_accuracy": 1.0}
