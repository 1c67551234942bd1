from dataclasses import replace
from pathlib import Path

import pytest

from dgnav.config import load_run_config
from dgnav.errors import ConfigError
from dgnav.model.policy import PlannerConfig

CONFIG_DIR = Path(__file__).parent.parent / "configs"
CONFIGS = sorted(CONFIG_DIR.glob("*.yaml"))


@pytest.mark.parametrize("path", CONFIGS, ids=lambda p: p.stem)
def test_shipped_configs_load(path):
    run = load_run_config(path)
    assert run.name == path.stem and run.train.planner == run.planner


def test_there_are_the_seven_models_of_the_ablations_and_the_reading_recipe():
    assert {p.stem for p in CONFIGS} == {"baseline", "dgnav", "esem", "einst", "gating", "gating_dropout",
                                         "gating_anneal", "dgnav_reading"}
    experiments = CONFIG_DIR.parent / "experiments" / "configs"
    relabel = load_run_config(experiments / "dgnav_relabel.yaml")
    assert relabel.train.relabel_share == 1.0 and relabel.planner.sub_instruction_pointer
    assert relabel.train.warmup_updates == 100 and relabel.train.lr_schedule == "update"
    # the same recipe on twice the training paths, nothing else changed
    aug = load_run_config(experiments / "dgnav_relabel_aug20.yaml")
    assert aug.planner == relabel.planner and aug.train == replace(relabel.train, augment_paths=20)
    # the notebooks' reading recipe: that on a planner a quarter the size, nothing else changed
    reading = load_run_config(CONFIG_DIR / "dgnav_reading.yaml")
    small = dict(hidden=128, graph_layers=2, text_layers=1, pano_layers=1)
    assert reading.planner == replace(aug.planner, **small)
    assert reading.train == replace(aug.train, planner=reading.planner)
    # the plain recipe is on that planner too (the defaults); the experiments above ran at "medium"
    plain = load_run_config(CONFIG_DIR / "dgnav.yaml").planner
    assert plain == replace(PlannerConfig(), **small) and relabel.planner == replace(
        plain, sub_instruction_pointer=True, hidden=256, graph_layers=4, text_layers=2, pano_layers=2)


@pytest.mark.parametrize("name, esem, einst", [("baseline_reading", False, False), ("esem_reading", True, False),
                                                ("einst_reading", False, True)])
def test_table_v_on_the_reading_recipe_changes_only_the_edge_terms(name, esem, einst):
    reading = load_run_config(CONFIG_DIR / "dgnav_reading.yaml")
    run = load_run_config(CONFIG_DIR.parent / "experiments" / "configs" / f"{name}.yaml")
    assert run.name == name
    assert (run.planner.use_esem, run.planner.use_einst) == (esem, einst)
    assert run.planner == replace(reading.planner, use_esem=esem, use_einst=einst)
    assert run.train == replace(reading.train, planner=run.planner)


@pytest.mark.parametrize("name, dropout_p, anneal", [("gating_reading", 0.0, False),
                                                     ("gating_dropout_reading", 0.3, False),
                                                     ("gating_anneal_reading", 0.3, True)])
def test_table_vi_on_the_reading_recipe_changes_only_the_training_strategy(name, dropout_p, anneal):
    reading = load_run_config(CONFIG_DIR / "dgnav_reading.yaml")
    run = load_run_config(CONFIG_DIR.parent / "experiments" / "configs" / f"{name}.yaml")
    assert run.name == name
    assert run.planner == replace(reading.planner, node_gating=True, geo_dropout_p=dropout_p)
    assert run.train == replace(reading.train, planner=run.planner, geo_anneal=anneal)


def test_presets_and_overrides():
    base = load_run_config(CONFIG_DIR / "baseline.yaml")
    assert not base.planner.use_esem and not base.planner.use_einst
    anneal = load_run_config(CONFIG_DIR / "gating_anneal.yaml")
    assert anneal.planner.node_gating and anneal.planner.geo_dropout_p == 0.3 and anneal.train.geo_anneal


@pytest.mark.parametrize("text, match", [
    ("name: x\nplanner: {hiden: 3}\n", r"planner: unknown key\(s\) \['hiden'\]; known: .*'hidden'"),
    ("name: x\ntrain: {epoch: 3}\n", "unknown key.*epoch"),
    ("name: x\ncolour: red\n", "unknown key.*colour"),
    ("name: x\ntrain: {epochs: 0}\n", "epochs"),
    ("name: a/b\n", "plain folder name"),
    ("name: ..\n", "plain folder name"),
    ("[1, 2", "not valid UTF-8 YAML"),
    # values that YAML parses but the field cannot take
    ("name: x\nseed: abc\n", "seed must be an integer"),
    ("name: x\nseed: -3\n", "seed must be an integer"),
    ("name: x\nseed: 1.5\n", "seed must be an integer"),
    ("name: x\nplanner: {hidden: -128, heads: -4}\n", "hidden, heads"),
    ("name: x\nplanner: {heads: 0}\n", "hidden, heads"),
    ("name: x\nplanner: {hidden: '128'}\n", r"PlannerConfig.hidden must be int, got '128' \(str\)"),
    ("name: x\nplanner: {use_esem: 'no'}\n", "PlannerConfig.use_esem must be bool"),
    ("name: x\nplanner: {omega_init: .nan}\n", "PlannerConfig.omega_init must be a finite number"),
    ("name: x\ntrain: {epochs: 2.5}\n", "PlannerTrainConfig.epochs must be int"),
    ("name: x\ntrain: {epochs: true}\n", "PlannerTrainConfig.epochs must be int"),
    ("name: x\ntrain: {epochs: '3'}\n", "PlannerTrainConfig.epochs must be int"),
    ("name: x\ntrain: {lr: .inf}\n", "PlannerTrainConfig.lr must be a finite number"),
    ("name: x\ntrain: {weight_decay: -1}\n", "weight_decay >= 0"),
    ("name: x\ntrain: {grad_clip: -5}\n", "grad_clip > 0"),
    ("name: x\ntrain: {paraphrases: 2.5}\n", "PlannerTrainConfig.paraphrases must be int"),
    ("name: x\ndagger: {iterations: 2, lr: -1.0}\n", "positive learning rates"),
    ("name: x\ndagger: {iterations: 2, teacher: bogus}\n", "DAggerConfig.teacher"),
    ("name: x\ndagger: {iterations: 2, gamma_fix: 7.0}\n", "DAggerConfig.gamma_fix"),
    ("name: x\ndagger: {iterations: 0, itrations: 5}\n", "unknown key.*itrations"),
    ("name: 123\n", "RunConfig.name must be str"),
])
def test_bad_configs_name_the_field(tmp_path, text, match):
    p = tmp_path / "bad.yaml"
    p.write_text(text)
    with pytest.raises(ConfigError, match=match):
        load_run_config(p)


def test_a_config_that_is_no_utf8_text_file_is_a_config_error(tmp_path):
    (tmp_path / "latin1.yaml").write_bytes("name: caf\xe9\n".encode("latin-1"))
    for path in (tmp_path / "latin1.yaml", tmp_path, tmp_path / "missing.yaml"):
        with pytest.raises(ConfigError, match=str(path.name)):
            load_run_config(path)


def test_the_seed_is_set_once_for_every_stage(tmp_path):
    p = tmp_path / "r.yaml"
    p.write_text("name: x\nseed: 3\ndataset: RxR_CE\ndagger: {iterations: 2}\n")
    run = load_run_config(p)
    assert run.train.seed == 3 and run.dagger.seed == 3 and run.dagger.teacher == "ndtw"
    assert run.dagger.max_planning_steps == 25  # RxR's budget, as in Stage A and evaluation
    p.write_text("name: x\ndataset: RxR_CE\ndagger: {iterations: 2, max_planning_steps: 9}\n")
    assert load_run_config(p).dagger.max_planning_steps == 9
    p.write_text("name: x\ndagger: {iterations: 2}\n")
    assert (load_run_config(p).dagger.teacher, load_run_config(p).dagger.max_planning_steps) == ("spl", 15)
    p.write_text("name: x\ntrain: {seed: 3}\n")
    with pytest.raises(ConfigError, match="unknown key.*seed"):
        load_run_config(p)
    p.write_text("name: x\ndagger: [1]\n")
    with pytest.raises(ConfigError, match="dagger: expected a mapping"):
        load_run_config(p)


def test_a_finished_planner_is_reused_only_for_the_same_config_and_data(tmp_path):
    import json

    from dgnav.stages.training import _finished_history
    from dgnav.train.stage_a_training import PlannerTrainConfig

    cfg = PlannerTrainConfig(epochs=2)
    data = {"train": "sha-a", "val_seen": "sha-b"}
    (tmp_path / "planner.pt").write_bytes(b"")
    history = {"config": json.loads(json.dumps(cfg.to_dict() | {"data": data})), "epochs": [{"epoch": 1}, {"epoch": 2}]}
    (tmp_path / "history.json").write_text(json.dumps(history))
    assert _finished_history(tmp_path, cfg, data) == history
    assert _finished_history(tmp_path, cfg, {**data, "train": "sha-c"}) is None  # other rollouts
    assert _finished_history(tmp_path, PlannerTrainConfig(epochs=3), data) is None  # another config


def test_another_training_seed_trains_into_its_own_folder_on_the_same_stage_a_data(tmp_path):
    from dgnav.config import seed_run_name

    p = tmp_path / "r.yaml"
    p.write_text("name: dgnav\ndagger: {iterations: 2}\n")
    run = load_run_config(p)
    assert run.with_training_seed(0) is run and seed_run_name("dgnav", 0) == "dgnav"
    other = run.with_training_seed(2)
    assert other.name == "dgnav_seed2" == seed_run_name("dgnav", 2)
    assert other.train.seed == 2 and other.dagger.seed == 2
    assert other.seed == 0  # the Stage A recordings are shared
    assert other.planner == run.planner
    p.write_text("name: dgnav\nseed: 3\n")  # the config's own seed names the folder too
    own = load_run_config(p)
    assert own.with_training_seed(3).name == "dgnav_seed3" and own.with_training_seed(3).train.seed == 3
    assert own.with_training_seed(0).name == "dgnav" and own.with_training_seed(0).seed == 3  # Stage A's data


def test_a_run_config_checks_its_fields_when_built_in_python_too():
    """RunConfig's own checks (not only load_run_config's): a name that is no plain folder name (either
    separator), a dataset other than R2R_CE / RxR_CE, a negative seed, bf16 on the CPU."""
    from dgnav.config import RunConfig

    for kwargs, match in [({"name": "a\\b"}, "plain folder name"),
                          ({"name": "x", "dataset": "R2R"}, "RunConfig.dataset"),
                          ({"name": "x", "seed": -1}, "RunConfig.seed must be >= 0"),
                          ({"name": "x", "device": "cpu", "precision": "bf16"}, "CUDA only")]:
        with pytest.raises(ConfigError, match=match):
            RunConfig(**kwargs)


def test_a_file_without_a_planner_preset_gets_the_dgnav_planner(tmp_path):
    """``planner.preset`` defaults to "dgnav" (the method), not the ETPNav baseline."""
    p = tmp_path / "r.yaml"
    p.write_text("name: x\n")
    assert load_run_config(p).planner == PlannerConfig.preset("dgnav") != PlannerConfig.preset("baseline")
    p.write_text("name: x\nplanner: {hidden: 64}\n")
    assert load_run_config(p).planner == replace(PlannerConfig.preset("dgnav"), hidden=64)
