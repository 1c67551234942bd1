"""The stages of the experiment, as the notebooks and the ``dgnav`` command call them; they live in
:mod:`.pretrain`, :mod:`.training` and :mod:`.evaluation`, and are all importable from here.

Each stage reads and writes under ``runs/<profile>/`` (:class:`~dgnav.run_paths.RunPaths`),
reuses what is already there when its config matches, and returns a small dict of results:

* :func:`pretrain_waypoints`     -> waypoints/predictor.pt, metrics on val_unseen (+ oracle)
* :func:`pretrain_view_encoder`  -> view_encoder/view_encoder.pt, accuracy on val_unseen views
* :func:`train_run`              -> planners/<name>/planner.pt from configs/<name>.yaml
* :func:`evaluate_run`           -> eval/<name>/<tag>/records.jsonl and summary.json
* :func:`evaluate_many`          -> the same for each gamma config of an ablation table, at each training seed
* :func:`calibrate_sigma`        -> sigma_stats.json from a run's val_seen sigma_t
* :func:`agreement_run`          -> a planner's teacher agreement on val_seen rollouts, true and shuffled words
"""

from dgnav.stages.evaluation import (
    agreement_run,
    calibrate_sigma,
    differing_traces,
    eval_tag,
    evaluate_many,
    evaluate_run,
    evaluate_seeds,
    load_sigma_stats,
    node_gate_means,
    node_gate_note,
    node_gate_values,
    paired_note,
    power_note_of,
    sigma_stats_path,
    trace_episode,
)
from dgnav.stages.pretrain import pretrain_view_encoder, pretrain_waypoints
from dgnav.stages.training import train_run, train_seeds, training_seeds

__all__ = ["agreement_run", "calibrate_sigma", "differing_traces", "eval_tag",
           "evaluate_many", "evaluate_run", "evaluate_seeds", "load_sigma_stats", "node_gate_means", "node_gate_note",
           "node_gate_values",
           "paired_note", "power_note_of", "pretrain_view_encoder", "pretrain_waypoints", "sigma_stats_path",
           "trace_episode", "train_run", "train_seeds", "training_seeds"]
