"""Stage B (docs/design.md 2.4b, 2.5): DAgger-style online imitation fine-tuning.

Per iteration i, ``episodes_per_iter`` training episodes are rolled out with the current
planner; at every step the executed action is the teacher's with probability

    sample_ratio = 0.75 ** (i // decay + 1)

and the planner's (greedy) otherwise; every visited step is labelled with the teacher's choice.
The planner is then updated with cross-entropy on those steps (AdamW, omega group, clipping;
non-finite losses are skipped and counted, and ``max_bad_steps`` in a row stop the run
naming the episodes). gamma stays at gamma_fix. Every ``val_every`` iterations the greedy planner
runs on a val_seen subset and the best checkpoint by SPL is kept. After each iteration ``dagger_last.pt``
(model, optimizer, iteration, RNG states, history) is written atomically, so a killed run
resumes at the next iteration; the result is ``planner.pt`` in the run folder.

The planner trains on the device it is on (:mod:`dgnav.devices`): the rollouts' policies call it
through :class:`~dgnav.devices.OnDevice` (the simulator and the agent stay on the CPU), and the
update batches are collated there.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass
from pathlib import Path

import numpy as np
import torch
import torch.nn.functional as F
from tqdm.auto import tqdm

from dgnav import checkpoint as ckpt_io
from dgnav.agent.map_agent import MapAgentConfig, run_episodes
from dgnav.agent.policies import PlannerPolicy, labelled_record
from dgnav.agent.teacher import GeodesicTeacher, make_teacher
from dgnav.devices import OnDevice, autocast, module_device
from dgnav.errors import ConfigError, DgnavError
from dgnav.io import json_safe, write_json
from dgnav.mapping.adaptive import GammaConfig
from dgnav.model.batch import token_to_action
from dgnav.model.policy import KIND
from dgnav.sim.env import NavEnv
from dgnav.train.loop import deterministic_training
from dgnav.train.run_log import RunLog
from dgnav.train.step_samples import StepSamples
from dgnav.validation import check_field_types, differing_keys


@dataclass(frozen=True)
class DAggerConfig:
    iterations: int = 20
    episodes_per_iter: int = 8
    decay: int = 5
    updates_per_iter: int = 4
    batch_size: int = 32
    lr: float = 1e-4
    omega_lr: float = 1e-3
    weight_decay: float = 0.01
    grad_clip: float = 1.0
    gamma_fix: float = 0.5
    max_planning_steps: int = 15
    max_bad_steps: int = 5
    teacher: str = "spl"  # "ndtw" for RxR
    val_every: int = 5  # validate on val_seen every k iterations (and after the last); 0 = never
    val_episodes: int = 24  # an evenly spread subset of the validation episodes
    rollout_envs: int = 4  # environments stepped in lock-step, the planner batched over them
    seed: int = 0

    def __post_init__(self):
        check_field_types(self)
        if self.teacher not in ("spl", "ndtw"):
            raise ConfigError(f"DAggerConfig.teacher must be 'spl' (R2R) or 'ndtw' (RxR), got {self.teacher!r}")
        if not self.lr > 0 or not self.omega_lr > 0 or self.weight_decay < 0 or not self.grad_clip > 0:
            raise ConfigError("DAggerConfig needs positive learning rates, weight_decay >= 0 and grad_clip > 0")
        if min(self.max_planning_steps, self.max_bad_steps) < 1 or self.seed < 0:
            raise ConfigError("DAggerConfig needs max_planning_steps and max_bad_steps >= 1 and seed >= 0")
        try:
            GammaConfig(gamma_fix=self.gamma_fix)
        except ConfigError as exc:
            raise ConfigError(f"DAggerConfig.gamma_fix: {exc}") from exc
        if min(self.iterations, self.episodes_per_iter, self.decay, self.updates_per_iter, self.batch_size,
               self.rollout_envs) < 1:
            raise ConfigError("DAggerConfig needs iterations, episodes_per_iter, decay, updates_per_iter, "
                              "batch_size, rollout_envs >= 1")
        if self.val_every < 0 or self.val_episodes < 1:
            raise ConfigError("DAggerConfig needs val_every >= 0 and val_episodes >= 1")

    def sample_ratio(self, iteration: int) -> float:
        return 0.75 ** (iteration // self.decay + 1)


class DAggerPolicy(PlannerPolicy):
    """Executes the teacher's action with probability ``ratio``, else the planner's; records labels."""

    def __init__(self, planner, view_encoder, words, teacher: GeodesicTeacher, ratio: float, rng):
        super().__init__(planner, view_encoder, words, rng=rng)
        self.teacher, self.ratio = teacher, ratio
        self.records = []

    def _record(self, graph, current, position, heading_rad):
        self._teacher_choice, record = labelled_record(self.teacher, graph, current, position, heading_rad)
        self.records.append(record)
        return record

    def _choose(self, record, probs):
        if self.rng.random() < self.ratio:
            return self._teacher_choice, float(probs[0])
        return token_to_action(record, int(np.argmax(probs)), record.num_visited), float(probs[0])


def validate(planner, view_encoder, waypoints_for, envs, episodes, words_of, agent: MapAgentConfig,
             seed: int = 0) -> dict[str, float]:
    """SR and SPL (%) of the greedy planner on ``episodes``, in lock-step over ``envs``; episode k's
    RNG is (seed, k), so the figure does not depend on when it is measured nor touch the training RNG."""
    words = words_of([e.instruction.instruction_text for e in episodes])
    planner = planner if isinstance(planner, OnDevice) else OnDevice(planner)
    jobs = [{"episode": e, "waypoints": waypoints_for(e.scene_id), "policy": PlannerPolicy(planner, view_encoder, w),
             "rng": np.random.default_rng([seed, k])} for k, (e, w) in enumerate(zip(episodes, words))]
    recs = run_episodes(envs, jobs, PlannerPolicy.decide_batch, agent)
    return {"val_sr": 100 * float(np.mean([r.metrics["SR"] for r in recs])),
            "val_spl": 100 * float(np.mean([r.metrics["SPL"] for r in recs]))}


@deterministic_training
def dagger(planner, view_encoder, waypoints_for, bench, episodes, words_of, out_dir, config: DAggerConfig | None = None,
           progress: bool = True, val_episodes=None, precision: str = "fp32", references: dict | None = None) -> dict:
    """Fine-tune ``planner`` in place on ``episodes`` (of a :class:`~dgnav.data.store.Benchmark`);
    ``precision`` "bf16" runs its rollouts and its updates' forward passes under autocast (CUDA only).
    ``references`` (episode id -> the dense ground-truth path, xy) is what the "ndtw" teacher
    follows, as in Stage A (:meth:`~dgnav.data.store.Benchmark.gt_locations`); an episode it lacks
    follows its reference path.

    With ``val_episodes`` (val_seen) and ``config.val_every``, the greedy planner is validated
    periodically; the best checkpoint by val SPL is kept as ``dagger_best.pt`` and becomes
    ``planner.pt`` (else the last iteration does)."""
    cfg = config or DAggerConfig()
    references = references or {}
    out_dir = Path(out_dir)
    device, actor = module_device(planner), OnDevice(planner, precision)  # actor: the rollouts' planner (CPU in, out)
    rng = np.random.default_rng(cfg.seed)
    torch.manual_seed(cfg.seed)
    opt = torch.optim.AdamW(planner.param_groups(cfg.lr, cfg.omega_lr), lr=cfg.lr, weight_decay=cfg.weight_decay)
    history, start = {"config": asdict(cfg), "iterations": []}, 0
    last = out_dir / "dagger_last.pt"
    if last.exists():
        state = ckpt_io.load_checkpoint(last, KIND)
        if state["train_config"] != asdict(cfg):
            raise ConfigError(f"{last}: written with another DAgger config (differs at "
                              f"{', '.join(differing_keys(state['train_config'], asdict(cfg)))}); use a new run "
                              f"folder or delete it")
        planner.load_state_dict(state["model"])
        opt.load_state_dict(state["optimizer"])
        ckpt_io.restore_rng(state["rng"], rng)
        history, start = state["history"], state["step"]
    agent = MapAgentConfig(max_planning_steps=cfg.max_planning_steps, gamma=GammaConfig(gamma_fix=cfg.gamma_fix))
    from dgnav.eval.evaluate import episode_subset

    val_set = episode_subset(list(val_episodes), cfg.val_episodes) if val_episodes and cfg.val_every else []
    scenes = bench.scenes(sorted({e.scene_id for e in list(episodes) + val_set}))
    envs = [NavEnv(scenes) for _ in range(cfg.rollout_envs)]
    best_path = out_dir / "dagger_best.pt"
    bad_in_row = 0
    log = RunLog(out_dir)
    if start:  # a kill after dagger_last.pt may have left these an iteration behind it
        write_json(out_dir / "dagger_history.json", json_safe(history))
        log.catch_up([(row["iteration"], row) for row in history["iterations"]])
    try:
        for it in tqdm(range(start, cfg.iterations), desc="DAgger", disable=not progress, initial=start,
                       total=cfg.iterations):
            ratio = cfg.sample_ratio(it)
            chosen = [episodes[int(k)] for k in rng.choice(len(episodes), cfg.episodes_per_iter, replace=False)]
            words = words_of([e.instruction.instruction_text for e in chosen])
            jobs = []
            for e, w, seed in zip(chosen, words, rng.integers(2 ** 63, size=len(chosen))):
                episode_rng = np.random.default_rng(seed)  # its own stream: lock-step order does not matter
                teacher = make_teacher(cfg.teacher, bench.navmesh(e.scene_id), e, references.get(str(e.episode_id)))
                jobs.append({"episode": e, "waypoints": waypoints_for(e.scene_id), "rng": episode_rng,
                             "policy": DAggerPolicy(actor, view_encoder, w, teacher, ratio, episode_rng)})
            recs = run_episodes(envs, jobs, PlannerPolicy.decide_batch, agent)  # batched rollouts
            srs = [rec.metrics["SR"] for rec in recs]
            rollouts = [{"episode_id": str(e.episode_id), "instructions": [e.instruction.instruction_text],
                         "views": j["policy"].stacked().astype(np.float32), "records": j["policy"].records}
                        for e, j in zip(chosen, jobs)]
            samples = StepSamples(rollouts, {e.instruction.instruction_text: w for e, w in zip(chosen, words)})
            samples.to(device)
            planner.train()
            losses = []
            for _ in range(cfg.updates_per_iter):
                idx = rng.choice(len(samples), min(cfg.batch_size, len(samples)), replace=False)
                inputs, labels = samples.batch(idx)
                with autocast(device, precision):
                    loss = F.cross_entropy(planner(inputs)["logits"], labels)
                opt.zero_grad()
                if not torch.isfinite(loss):
                    bad_in_row += 1
                    if bad_in_row >= cfg.max_bad_steps:
                        raise DgnavError(f"DAgger: {bad_in_row} non-finite losses in a row ({samples.describe(idx)})")
                    continue
                bad_in_row = 0
                loss.backward()
                torch.nn.utils.clip_grad_norm_(planner.parameters(), cfg.grad_clip)
                opt.step()
                losses.append(loss.item())
            planner.eval()
            row = {"iteration": it + 1, "sample_ratio": ratio,
                   "loss": float(np.mean(losses)) if losses else float("nan"),
                   "train_sr": float(np.mean(srs)), "steps": len(samples)}
            if val_set and ((it + 1) % cfg.val_every == 0 or it + 1 == cfg.iterations):
                row.update(validate(actor, view_encoder, waypoints_for, envs, val_set, words_of, agent, cfg.seed))
                if row["val_spl"] > history.get("best", {}).get("val_spl", -1.0):
                    history["best"] = {"iteration": it + 1, "val_spl": row["val_spl"]}
                    ckpt_io.save_checkpoint(best_path, {"kind": KIND, "model": planner.state_dict(),
                                                        "model_config": planner.config.to_dict(), "step": it + 1})
            history["iterations"].append(row)
            ckpt_io.save_checkpoint(last, {"kind": KIND, "model": planner.state_dict(),
                                           "model_config": planner.config.to_dict(), "train_config": asdict(cfg),
                                           "optimizer": opt.state_dict(), "step": it + 1,
                                           "rng": ckpt_io.rng_state(rng), "history": history})
            write_json(out_dir / "dagger_history.json", json_safe(history))
            log.log(it + 1, row)  # after the checkpoint: a resumed run never logs an iteration twice
    finally:
        for env in envs:
            env.close()
        log.close()
    step = cfg.iterations
    if "best" in history:  # the best validated iteration, not the last
        planner.load_state_dict(ckpt_io.load_checkpoint(best_path, KIND)["model"])
        step = history["best"]["iteration"]
    ckpt_io.save_checkpoint(out_dir / "planner.pt", {"kind": KIND, "model": planner.state_dict(),
                                                     "model_config": planner.config.to_dict(),
                                                     "step": step, "history": history})
    return history
