import pytest

from dgnav.data.augment import paraphrases
from dgnav.data.path_facts import analyse_path
from dgnav.data.store import Benchmark
from dgnav.errors import ConfigError


@pytest.mark.slow
def test_paraphrases_describe_the_episodes_path_and_are_reproducible(smoke_benchmark):
    bench = Benchmark(smoke_benchmark[0])
    episodes = bench.episodes("R2R_CE", "train")[:6]
    texts = paraphrases(bench, "R2R_CE", episodes, k=4, seed=3)
    assert texts == paraphrases(bench, "R2R_CE", episodes, k=4, seed=3)
    assert texts != paraphrases(bench, "R2R_CE", episodes, k=4, seed=4)
    for e in episodes:
        alts = texts[str(e.episode_id)]
        assert len(alts) == 4 and len(set(alts)) > 1 and all(20 <= len(t.split()) <= 45 for t in alts)
        facts = analyse_path(bench.scene(e.scene_id), e.reference_path_xy, e.start_heading_rad)
        if facts.stop_object is not None:  # the stop target the benchmark's own instruction names
            target = f"{facts.stop_object.color} {facts.stop_object.category}"
            assert target in e.instruction.instruction_text.lower()
            assert all(target in t.lower() for t in alts)


def test_paraphrases_refuse_an_unknown_dataset_or_a_negative_count(smoke_benchmark):
    bench = Benchmark(smoke_benchmark[0])
    with pytest.raises(ConfigError, match="unknown dataset"):
        paraphrases(bench, "REVERIE", [], 2)
    with pytest.raises(ConfigError, match="k must be"):
        paraphrases(bench, "R2R_CE", [], -1)
