"""Batch estimation of one object's directory: the fused posterior and one per trial."""
from __future__ import annotations

from dataclasses import dataclass, field, replace

import numpy as np

from core.errors import DataQualityError
from core.trial.records import Gaussian1, TrialSet
from fgtip.graph.object_stage import between_trial_sd, object_posterior, summarize_trial
from fgtip.graph.posterior import Posterior
from fgtip.graph.predictive import PredictiveParams, TrialPredictive, check_trial, failure_warning
from fgtip.graph.problem import ObjectProblem, Priors, edge_geometry
from fgtip.graph.random_effects import outliers
from fgtip.preprocess.push import SlipMeasurement, prepare_push, rest_orientation
from fgtip.preprocess.tip import PreparedTrial, prepare_trial
from fgtip.settings import EstimatorSettings


@dataclass
class Result:
    fused: Posterior | None
    per_trial: dict[int, Posterior]
    prepared: dict[int, PreparedTrial]
    slip: SlipMeasurement | None
    priors: Priors
    rejected: list[tuple[int, str]] = field(default_factory=list)
    warnings: list[str] = field(default_factory=list)
    summaries: dict = field(default_factory=dict)  # trial index -> TrialSummary (random-effects fusion)
    between_trial_sd: dict = field(default_factory=dict)  # parameter -> SD of the trials' scatter
    settings: EstimatorSettings = field(default_factory=EstimatorSettings)  # what produced this result
    predictive: dict[int, TrialPredictive] = field(default_factory=dict)  # trial index -> its predictive check


def resolve_priors(ts: TrialSet, settings: EstimatorSettings, x_c: tuple | None = None,
                   width: tuple | None = None) -> Priors:
    """Command-line (mean[, sd]) overrides meta.json; an SD of 0 or none means 'given' and gets
    settings.x_c_given_sd, since x_c is never treated as exact."""
    def pick(override, from_meta, given_sd):
        if override is not None:
            mean, sd = override[0], (override[1] if len(override) > 1 else None)
        elif from_meta is not None:
            mean, sd = from_meta.mean, from_meta.sd
        else:
            return None, False
        given = not sd
        return Gaussian1(mean, sd if sd else given_sd), given
    xp, given = pick(x_c, ts.meta.x_c, settings.x_c_given_sd)
    wp, _ = pick(width, ts.meta.width, settings.width_given_sd)
    return Priors(x_c=xp, width=wp, x_c_given=given)


def push_slip(ts: TrialSet, settings: EstimatorSettings) -> SlipMeasurement:
    """Mode 1's slip force from ts's push, the sensor's orientation from the first trial's rest
    pose where the push has no pose stream; DataQualityError when the push shows no slip."""
    rest_q = next((q for tr in ts.trials if (q := rest_orientation(tr.pose)) is not None), None)
    return prepare_push(ts.push, ts.meta, settings, base_q_tip=rest_q)


def fall_back_to_vision(priors: Priors, vision: Gaussian1 | None, prepared, given_sd: float) -> tuple[Priors, str]:
    """Vision's x_c prior (meta.json's vision_x_c_prior) when there is no other x_c and the trials
    cannot give m a length themselves (no far-edge trial, or no near one, or no width): a session
    that planned two pivots and stopped - or was stopped - before both edges were recorded.
    (priors, why; "" when nothing changed). An SD of 0 is "given", as on the command line."""
    edges = {p.far_edge for p in prepared}
    if priors.x_c is not None or vision is None or (edges == {False, True} and priors.width is not None):
        return priors, ""
    missing = "no far-edge trial" if True not in edges else "no near-edge trial" if False not in edges else "no width"
    return (replace(priors, x_c=Gaussian1(vision.mean, vision.sd or given_sd), x_c_given=not vision.sd),
            f"x_c from vision's prior in meta.json (vision_x_c_prior {vision.mean:.4f} +/- {vision.sd:.4f} m): "
            f"{missing} to give m a length, so m rests on that prior")


def estimate(ts: TrialSet, settings: EstimatorSettings = EstimatorSettings(), x_c=None, width=None,
             per_trial: bool = True) -> Result:
    priors = resolve_priors(ts, settings, x_c, width)
    warnings: list[str] = []
    rejected = list(ts.rejected)
    slip = None
    if ts.push is not None:
        try:
            slip = push_slip(ts, settings)
            warnings += list(slip.warnings)
        except DataQualityError as e:
            warnings.append(f"mu_t not estimated: {e}")
    else:
        warnings.append("no Mode 1 push recorded: mu_t not estimated")
    prepared = {}
    for tr in ts.trials:
        try:
            p = prepare_trial(tr, settings)
        except DataQualityError as e:
            rejected.append((tr.index, str(e)))
            continue
        prepared[tr.index] = p
        warnings += list(p.warnings)
    for idx, why in rejected:
        warnings.append(f"trial {idx:02d} rejected: {why}")
    if not prepared:
        return Result(None, {}, {}, slip, priors, rejected, warnings, settings=settings)
    priors, why = fall_back_to_vision(priors, ts.meta.x_c_fallback, prepared.values(), settings.x_c_given_sd)
    if why:
        warnings.append(why)
    gravity = ts.meta.gravity
    prob = ObjectProblem(settings, gravity, priors, slip)
    for p in prepared.values():
        prob.add_trial(p)
    if settings.fusion == "joint":
        fused = prob.solve()
        summaries, gauge, between = {}, {}, {}
    else:
        meta = {tr.index: tr.meta for tr in ts.trials}
        summaries, gauge = {}, {}
        for idx, p in prepared.items():
            tr = next(t for t in ts.trials if t.index == idx)
            def reprepare(c, tr=tr):
                return prepare_trial(replace(tr, meta=replace(tr.meta, pad_compliance=c)), settings)
            summaries[idx], gauge[idx] = summarize_trial(p, settings, gravity, meta[idx].fingertip_radius,
                                                         meta[idx].skid_frac, meta[idx].pad_compliance_range, reprepare)
            warnings += [f"trial {idx:02d}: intervals widened: {f}" for f in summaries[idx].discrepancy.flags]
        fused, pooled = object_posterior(prob, list(summaries.values()), gauge)
        between = between_trial_sd(fused, pooled, slip)
    if not fused.converged:
        warnings.append(f"the fused solve did not converge in {settings.max_iterations} iterations")
    if not fused.identified:
        warnings.append(identification_warning(prob))
    if per_trial:
        singles = per_group(ts, prepared, settings, priors, slip, fused, summaries, gauge)
    else:
        singles = {}
    if summaries:  # a trial against the others pooled (leave one out), within its own SD
        warnings += consistency_warnings(fused, {}, settings.consistency_sd)
        for edge in (False, True):
            group = [sm for sm in summaries.values() if sm.far_edge == edge]
            warnings += [f"trial {idx:02d}: {name} differs from the other trials' by {z:+.1f} SD: inspect it "
                         f"(finger or table slip, wrong pivot)" for idx, name, z in outliers(group, settings.consistency_sd)]
    else:
        warnings += consistency_warnings(fused, singles, settings.consistency_sd)
    checks = predictive_checks(ts, prepared, settings, priors, slip, fused, summaries)
    warnings += [failure_warning(c, PredictiveParams().inside_bar) for c in checks.values() if not c.passed]
    return Result(fused, singles, prepared, slip, priors, rejected, warnings, summaries, between, settings, checks)


def predictive_checks(ts: TrialSet, prepared: dict[int, PreparedTrial], settings: EstimatorSettings, priors: Priors,
                      slip: SlipMeasurement | None, fused: Posterior, summaries: dict,
                      params: PredictiveParams = PredictiveParams()) -> dict[int, TrialPredictive]:
    """Each trial's posterior predictive check (fgtip.graph.predictive): leave-one-out where
    another trial over its edge remains (the object stage over the others' summaries; the
    random-effects fusion only), else in-sample."""
    out = {}
    for idx, p in sorted(prepared.items()):
        if idx not in fused.nuisance or idx not in fused.noise:
            continue
        post, basis = fused, "in_sample"
        others = [s for i, s in summaries.items() if i != idx]
        if idx in summaries and any(s.far_edge == p.far_edge for s in others):
            prob = ObjectProblem(settings, ts.meta.gravity, priors, slip)
            for i, q in prepared.items():
                if i != idx:
                    prob.add_trial(q)
            post, basis = object_posterior(prob, others, {})[0], "leave_one_out"
        out[idx] = check_trial(idx, p.block, fused.nuisance[idx], fused.noise[idx]["sigma_tau_Nm"], post, basis,
                               slip, params, edge_geometry(settings))
    return out


def _groups(ts: TrialSet, prepared: dict[int, PreparedTrial]) -> list[list[int]]:
    group_of = {tr.index: tr.meta.group if tr.meta.group is not None else -tr.index
                for tr in ts.trials if tr.index in prepared}
    groups: dict[int, list[int]] = {}
    for idx, g in group_of.items():
        groups.setdefault(g, []).append(idx)
    return list(groups.values())


def per_group(ts: TrialSet, prepared: dict[int, PreparedTrial], settings: EstimatorSettings, priors: Priors,
              slip: SlipMeasurement | None, fused: Posterior, summaries: dict | None = None,
              gauge: dict | None = None) -> dict[int, Posterior]:
    """Each trial's own posterior, by trial index: its group's (the trials meta "group" ties
    together, such as a session trial's near and far edge, whose m needs both), or its own. With
    summaries (the random-effects fusion) it is the object stage over the group's own."""
    groups = _groups(ts, prepared)
    if len(groups) == 1:
        return {idx: fused for idx in groups[0]}
    out = {}
    for members in groups:
        one = ObjectProblem(settings, ts.meta.gravity, priors, slip)
        for idx in members:
            one.add_trial(prepared[idx])
        post = (object_posterior(one, [summaries[i] for i in members], {i: gauge[i] for i in members})[0]
                if summaries else one.solve())
        out.update({idx: post for idx in members})
    return out


def consistency_warnings(fused: Posterior, singles: dict[int, Posterior], k: float) -> list[str]:
    """Trials that disagree with the fused estimate, and arc pivots far from the vision pivot
    (vision error, or the object slid): things a person should look at."""
    out = []
    for idx, d in fused.nuisance.items():
        delta, sd_v = np.asarray(d["delta"]["mean"]), d.get("pivot_sd")
        if sd_v and np.linalg.norm(delta) > k * sd_v:
            out.append(f"trial {idx:02d}: the arc's pivot is {1e3 * np.linalg.norm(delta):.1f} mm from the vision "
                       f"pivot ({np.linalg.norm(delta) / sd_v:.1f} SD): vision error, or the object slid")
    firsts = {}
    for idx, post in sorted(singles.items()):  # one per group
        firsts.setdefault(id(post), (idx, post))
    if len(firsts) < 2:
        return out
    for name in ("theta_star", "m_z_c"):
        f = fused.estimate(name)
        if f.mean is None:
            continue
        for idx, post in firsts.values():
            e = post.estimate(name)
            if e.mean is None or e.sd <= f.sd:
                continue
            z = (e.mean - f.mean) / np.sqrt(e.sd ** 2 - f.sd ** 2)
            if abs(z) > k:
                out.append(f"trial {idx:02d}: {name} differs from the fused estimate by {z:+.1f} SD: "
                           f"inspect it (finger or table slip, wrong pivot)")
    return out


def identification_warning(prob: ObjectProblem) -> str:
    why = ("one pivot and no x_c prior" if not prob.has_far else
           "trials over both edges but no footprint width" if prob.has_near else
           "far-edge trials only, without x_c prior and width")
    return (f"m is not identified ({why}): press-and-pull observes only m*x_c and m*z_c; "
            f"m, x_c, z_c and mu_t are not reported. Give --x-c MEAN,SD, or --width with trials "
            f"over both edges.")
