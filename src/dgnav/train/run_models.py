"""The frozen models of a run folder (:class:`~dgnav.run_paths.RunPaths`), loaded once per process:
the MiniLM instruction encoder and its cache, the checkpoints, and :class:`ModelSpec`, the
evaluation models of a profile."""

from __future__ import annotations

import functools
from dataclasses import dataclass
from pathlib import Path

from dgnav.run_paths import RunPaths


def instruction_encoder(layer: int, device: str = "cpu"):
    """MiniLM up to hidden state ``layer``, once per process, layer and device (its weights load on first use, ~3 s)."""
    return _instruction_encoder(int(layer), str(device))  # one cache key however the arguments are passed


@functools.lru_cache(maxsize=2)
def _instruction_encoder(layer: int, device: str):
    from dgnav.model.encoders import InstructionEncoder, InstructionEncoderConfig

    return InstructionEncoder(InstructionEncoderConfig(layer=layer), device=device)


@functools.lru_cache(maxsize=16)
def _checkpoint(kind: str, path: str, sha256: str, device: str = "cpu"):
    """A loaded frozen model on ``device``, once per process, checkpoint content (sha256 in the key) and device."""
    if kind == "predictor":
        from dgnav.mapping.waypoints import load_predictor

        return load_predictor(path, device)
    if kind == "view_encoder":
        from dgnav.model.view_encoder import load_view_encoder

        return load_view_encoder(path, device)
    from dgnav.model.policy import load_planner

    return load_planner(path, device)


def words_lookup(paths: RunPaths, layer: int, device="cpu"):
    """texts -> list of MiniLM word features (L, 384) from hidden state ``layer`` (a planner's
    ``text_layer``), through the disk cache; what is not cached yet is encoded on ``device``."""
    from dgnav.model.encoders import InstructionCache

    cache = InstructionCache(instruction_encoder(layer, str(device)), paths.instruction_cache)
    return lambda texts: [e.words for e in cache.get_many(list(texts))]


@dataclass(frozen=True)
class ModelSpec:
    """A picklable recipe for the evaluation models of a profile (built again in each worker), on
    ``device`` (a :mod:`dgnav.devices` setting, resolved in each worker); the planner runs there
    behind :class:`~dgnav.devices.OnDevice` (CPU inputs from the agent, bf16 autocast with
    ``precision`` "bf16"). The device is not part of :meth:`fingerprint`."""

    profile: str
    policy: str = "planner"
    planner_name: str = "dgnav"
    waypoints: str = "learned"  # or "oracle"
    device: str = "cpu"
    precision: str = "fp32"

    def __post_init__(self):
        from dgnav.devices import check_device, check_precision

        check_device(self.device, "ModelSpec.device")
        check_precision(self.precision, field="ModelSpec.precision")

    def files(self) -> dict[str, Path]:
        paths = RunPaths(self.profile)
        files = {} if self.waypoints == "oracle" else {"predictor": paths.predictor}
        if self.policy == "planner":
            files |= {"view_encoder": paths.view_encoder, "planner": paths.planner(self.planner_name)}
        return files

    def fingerprint(self) -> dict:
        """sha256 of every checkpoint the evaluation uses (so a retrained model is never mixed up)."""
        from dgnav.io import sha256_file

        return {k: sha256_file(v) for k, v in self.files().items()}

    def __call__(self):
        from dgnav.devices import OnDevice, resolve_device
        from dgnav.eval.evaluate import Models

        paths = RunPaths(self.profile)
        device = resolve_device(self.device, "ModelSpec.device")
        models = {k: _checkpoint(k, str(path), sha, str(device)) for (k, path), sha in
                  zip(self.files().items(), self.fingerprint().values())}
        if self.waypoints == "oracle":
            from dgnav.agent.teacher_eval import oracle_factory
            from dgnav.data.store import Benchmark

            waypoints_for = oracle_factory(Benchmark(paths.benchmark))
        else:
            waypoints_for = _Shared(models["predictor"])
        if self.policy != "planner":
            return Models(waypoints_for)
        planner = OnDevice(models["planner"], self.precision)
        return Models(waypoints_for, models["view_encoder"], planner,
                      words_lookup(paths, planner.config.text_layer, device))


class _Shared:
    """One waypoint source for every scene."""

    def __init__(self, source):
        self.source = source

    def __call__(self, scene_id):
        return self.source
