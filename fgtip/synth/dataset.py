"""Synthetic object directories: in memory (fast tests) or written in the trial format."""
from __future__ import annotations

import os
from dataclasses import dataclass, replace

import numpy as np

from core.noise import NoiseModel
from core.trial.reader import apply_overrides, parse_meta
from core.trial.records import FtStream, PoseStream, Push, Trial, TrialSet
from core.trial.writer import write_json, write_push, write_trial
from fgtip.synth.generator import TrialSpec, base_meta, simulate_push, simulate_trial
from fgtip.synth.objects import SynthObject


@dataclass(frozen=True)
class SynthDataset:
    meta: dict
    trials: tuple[tuple[int, FtStream, PoseStream, dict], ...]  # (index, ft, pose, overrides)
    push: tuple[FtStream, PoseStream] | None
    truth: dict  # per-trial true pivots (by index), the push's true forces ('push')


def synthesize(obj: SynthObject, n_trials: int = 1, seed: int = 0, noise: NoiseModel = NoiseModel(),
               spec: TrialSpec = TrialSpec(), x_c_prior_sd: float | None = 5e-4,
               width_sd: float | None = None, edges: tuple[str, ...] = ("near",), push: bool = True,
               prior_error: bool = True) -> SynthDataset:
    """Trials cycle through `edges`; each trial gets its own vision pivot (trial_XX_meta.json)."""
    rng = np.random.default_rng(seed)
    push_data = simulate_push(obj, spec, noise, rng) if push else None
    trials, truth, first_vision = [], {}, None
    if push_data is not None:
        truth["push"] = push_data[2]
        push_data = push_data[:2]
    for i in range(n_trials):
        edge = edges[i % len(edges)]
        ft, pose, vision, true_pivot = simulate_trial(obj, replace(spec, edge=edge), noise, rng)
        first_vision = first_vision or vision
        trials.append((i + 1, ft, pose, {"pivot": vision, "edge": edge}))
        truth[i + 1] = true_pivot
    meta = base_meta(obj, spec, first_vision or {}, rng, x_c_prior_sd, width_sd, prior_error)
    meta["synthetic"] = {"seed": seed, "generator": "fgtip.synth"}
    return SynthDataset(meta=meta, trials=tuple(trials), push=push_data, truth=truth)


def to_trial_set(ds: SynthDataset, source: str = "<synthetic>") -> TrialSet:
    meta = parse_meta(source + "/meta.json", ds.meta)
    trials = []
    for idx, ft, pose, ov in ds.trials:
        tmeta, attempts = apply_overrides(f"{source}/trial_{idx:02d}_meta.json", meta, ov)
        trials.append(Trial(index=idx, ft=ft, pose=pose, meta=tmeta, source=source, attempts=attempts))
    push = Push(ft=ds.push[0], pose=ds.push[1], source=source) if ds.push else None
    return TrialSet(path=source, meta=meta, trials=tuple(trials), push=push)


def write_dataset(ds: SynthDataset, directory: str, gz: bool = True) -> str:
    os.makedirs(directory, exist_ok=True)
    write_json(os.path.join(directory, "meta.json"), ds.meta)
    for idx, ft, pose, ov in ds.trials:
        write_trial(directory, idx, ft, pose, overrides=ov, gz=gz)
    if ds.push:
        write_push(directory, *ds.push, gz=gz)
    return directory
