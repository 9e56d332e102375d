"""Small synthetic datasets shared by the tests."""
from __future__ import annotations

import dataclasses
import json
import os
import subprocess
import sys

from fgtip.synth.dataset import synthesize, write_dataset
from fgtip.synth.generator import TrialSpec
from fgtip.synth.objects import OBJECTS

FAST = dataclasses.replace(TrialSpec(), speed=0.01)  # shorter trials, same physics


def make_dir(path, obj="box", n_trials=1, seed=0, gz=False, **kw) -> str:
    kw.setdefault("spec", FAST)
    ds = synthesize(OBJECTS[obj], n_trials=n_trials, seed=seed, **kw)
    return write_dataset(ds, str(path), gz=gz)


def run_cli(*args, cwd=None) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, *args], capture_output=True, text=True, cwd=cwd)


def load_json(path) -> dict:
    with open(path) as f:
        return json.load(f)


def rewrite_csv(path, fn):
    """Apply fn to the list of lines of a plain CSV."""
    with open(path) as f:
        lines = f.read().splitlines()
    lines = fn(lines)
    with open(path, "w") as f:
        f.write("\n".join(lines) + ("\n" if lines else ""))


def edit_json(path, fn):
    d = load_json(path)
    fn(d)
    with open(path, "w") as f:
        json.dump(d, f)


def write_scripted_trial(directory: str, spec, ft_stream, pose_stream, meta: dict, x_c_sd: float = 5e-4,
                         pivot_error_m=(0.002, 0.001)) -> str:
    """A sim press-and-pull as trial 1 of a directory, with x_c given (an SD, never exact), the
    truth for the report, and the scripted (exact) pivot moved by pivot_error_m = (along x_O,
    along z) with a 2 mm SD, as vision would give it: the estimate must find the pivot itself."""
    import numpy as np

    from core.trial.writer import write_json, write_trial
    axis = np.asarray(meta["pivot"]["axis"], float)
    x_O = np.cross(axis, [0.0, 0.0, 1.0])
    point = np.asarray(meta["pivot"]["point"], float) + pivot_error_m[0] * x_O + [0, 0, pivot_error_m[1]]
    meta = {**meta, "x_c": {"mean": spec.x_c, "sd": x_c_sd}, "ground_truth": spec.truth(),
            "pivot": {**meta["pivot"], "point": point.tolist(), "sd_m": 0.002}}
    write_json(os.path.join(directory, "meta.json"), meta)
    write_trial(directory, 1, ft_stream, pose_stream)
    return directory


def estimate(directory: str) -> dict:
    """Run the fgtip.estimate CLI on a directory and return its report."""
    p = run_cli("-m", "fgtip.estimate", directory, "--quiet")
    assert p.returncode == 0, p.stderr
    return load_json(os.path.join(directory, "report.json"))


def independent_fit(directory: str) -> dict:
    """m, z_c, mu_t of a session's trial directory without the factor graph: per trial the linear
    moment fit tau = A cos(theta) - B sin(theta) (+ sign b) about the arc's circle-fit pivot
    (A = m g x_arm, B = m g z_c), the near and far edges' A summed over the width (x_arm + x_arm'
    = W), z_c from B, mu_t from the push's slip force. It shares the estimator's preprocessing
    (the samples lifted into the pivot frame; the same fit seeds the graph) but not the graph, the
    pivot offsets, bias drift and hysteresis priors, the noise scales or the fusion: it checks
    that those do not move the estimate away from what the samples say, not the lifting."""
    import numpy as np

    from core.trial.reader import read_trial_set
    from fgtip.preprocess.push import prepare_push
    from fgtip.preprocess.tip import moment_least_squares, prepare_trial
    from fgtip.settings import EstimatorSettings

    st = EstimatorSettings()
    ts = read_trial_set(directory)
    g, W = ts.meta.gravity, ts.meta.width.mean
    fits = {"near": [], "far": []}
    for tr in ts.trials:
        fits[tr.meta.edge].append(moment_least_squares(prepare_trial(tr, st)))
    (A_near, B_near), (A_far, B_far) = (np.mean(fits[e], axis=0) for e in ("near", "far"))
    m = (A_near + A_far) / (g * W)
    slip = prepare_push(ts.push, ts.meta, st, ts.trials[0].pose.base_q_tip[0])
    return {"m": m, "z_c": 0.5 * (B_near + B_far) / (m * g), "mu_t": slip.f_t / (m * g + slip.f_down)}


def offset_contact_moment(ts, index: int, delta_Nm: float, quiet_N: float = 0.3, after_s: float | None = None):
    """ts with trial `index`'s F/T made inconsistent: delta_Nm [N m] added to the applied moment
    about the pivot axis y_O (a sensor torque along y_O as the sensor held it) on every sample in
    contact (|f| > quiet_N), from after_s [s] on if given - as if the sensor's offset jumped when
    the finger touched, and the tare before and after saw nothing."""
    import numpy as np
    from scipy.spatial.transform import Rotation
    trials = []
    for tr in ts.trials:
        if tr.index == index:
            w = tr.ft.wrench.copy()
            k = np.clip(np.searchsorted(tr.pose.t, tr.ft.t), 0, len(tr.pose.t) - 1)
            base_R_sensor = Rotation.from_quat(tr.pose.base_q_tip[k]) * Rotation.from_quat(tr.meta.tip_q_sensor)
            y_S = base_R_sensor.inv().apply(np.tile(np.asarray(tr.meta.pivot.axis, float), (len(k), 1)))
            on = np.linalg.norm(w[:, :3], axis=1) > quiet_N
            if after_s is not None:
                on &= tr.ft.t >= after_s
            w[on, 3:] -= delta_Nm * y_S[on]  # the load on the object is the sensor's reaction
            tr = dataclasses.replace(tr, ft=dataclasses.replace(tr.ft, wrench=w))
        trials.append(tr)
    return dataclasses.replace(ts, trials=tuple(trials))
