"""The random-effects estimate of one object, in two stages.

1. Each trial alone, in its own graph (moment balance, arc, vision pivot, bias windows,
   hysteresis; no x_c prior, so x_c is the 1 m gauge): its amplitudes phi = (A, B) with the
   nuisances marginalised, and its model discrepancy (fgtip.graph.discrepancy).
2. The trials pooled per edge with a between-trial covariance (fgtip.graph.random_effects), then
   a small graph over the object's variables (m, x_c, z_c, mu_t, width): one factor per edge
   tying g (m x_arm, m z_c) to the pooled amplitudes, the x_c and width priors (or the gauge), and
   the Mode 1 slip factor.
In the linear-Gaussian limit stage 1 + 2 with T = 0 and no discrepancy is the joint graph of
fgtip.graph.problem (the marginal of a Gaussian is its Schur complement).
"""
from __future__ import annotations

import dataclasses
import math

import gtsam
import numpy as np

from core.models import residuals as res
from fgtip.graph.covariance import joint_covariance
from fgtip.graph.discrepancy import discrepancy
from fgtip.graph.factors import block_factor, read
from fgtip.graph.gauss_newton import gauss_newton
from fgtip.graph.posterior import Posterior
from fgtip.graph.problem import ObjectProblem, Priors, edge_geometry
from fgtip.graph.random_effects import Pooled, TrialSummary, pool
from fgtip.preprocess.skid import without_skid
from fgtip.preprocess.tip import PreparedTrial
from fgtip.settings import EstimatorSettings


def summarize_trial(p: PreparedTrial, settings: EstimatorSettings, gravity: float,
                    fingertip_radius: float | None = None, skid_frac=None, compliance_range=None,
                    reprepare=None) -> tuple[TrialSummary, Posterior]:
    """Stage 1: the trial's amplitudes, their covariance and discrepancy; and its gauge posterior
    (for the nuisances in the report). A cell quantity known only within a range (the skid
    fraction; the pad compliance, with reprepare(compliance) -> PreparedTrial) is taken at its
    middle, and its spread comes from a second solve at the range's top (the effect being close
    to linear over it): the skid's varies from trial to trial, the compliance's repeats."""
    skid = skid_frac is not None and bool(fingertip_radius)
    mid = 0.5 * (skid_frac[0] + skid_frac[1]) if skid else 0.0
    r_tip = fingertip_radius or 0.0
    base = without_skid(p, mid, r_tip)
    phi, cov, x, one, post = _gauge_amplitudes(base, settings, gravity)

    def half_range(q: PreparedTrial, s: EstimatorSettings = settings) -> np.ndarray:
        return _gauge_amplitudes(q, s, gravity)[0] - phi  # phi at the range's top less at its middle
    d_skid = half_range(without_skid(p, skid_frac[1], r_tip)) if skid and skid_frac[1] > skid_frac[0] else None
    d_comp = None
    if compliance_range is not None and reprepare is not None and compliance_range[1] > compliance_range[0]:
        d_comp = half_range(without_skid(reprepare(compliance_range[1]), mid, r_tip))
    edge = settings.edge_radius_range_m
    d_edge = None
    if edge is not None and edge[1] > edge[0]:
        d_edge = half_range(base, dataclasses.replace(settings, edge_radius_range_m=(edge[1], edge[1])))
    disc = discrepancy(one.trials[0], x, one.sigma_tau[p.index], cov, d_skid, d_comp, one.rho, d_edge)
    return TrialSummary(p.index, p.far_edge, phi, cov, disc), post


def _gauge_amplitudes(p: PreparedTrial, settings: EstimatorSettings, gravity: float):
    one = ObjectProblem(settings, gravity, Priors(None, None), None)
    one.arm_shift = 0.0  # the amplitudes about the contact; stage 2 takes the inset
    one.add_trial(p)
    post = one.solve()
    x = one.point(one.values, p)
    i_m, i_z = post.index("m"), post.index("z_c")
    m, z = x["m"], x["z_c"] - one.rho  # above the rounding's centre: the gauge scales this, not z_c
    x_arm = (x["width"] - x["x_c"]) if p.far_edge else x["x_c"]  # the gauge's: 1 m
    J = gravity * np.array([[x_arm, 0.0], [z, m]])
    cov = J @ post.cov[np.ix_([i_m, i_z], [i_m, i_z])] @ J.T
    return gravity * np.array([m * x_arm, m * z]), cov, x, one, post


def object_posterior(prob: ObjectProblem, summaries: list[TrialSummary],
                     gauge_posts: dict[int, Posterior]) -> tuple[Posterior, list[Pooled]]:
    """Stage 2 over prob's object variables; prob (with the same trials added) supplies the priors,
    the slip measurement and what is identified."""
    g = prob.gravity
    pooled = [pool([s for s in summaries if s.far_edge == far]) for far in (False, True)
              if any(s.far_edge == far for s in summaries)]
    ov = {v.name: v for v in prob.object_vars()}
    G = gtsam.NonlinearFactorGraph()
    prob.add_object_factors(G, ov)
    values = _initial(prob, pooled, ov)
    cov_phi, uniform_phi = _edge_range_rows(prob, pooled, read(values, ov["m"]))
    for pl, C in zip(pooled, cov_phi):
        L = np.linalg.cholesky(np.linalg.inv(C))  # whitening: L' r has unit covariance
        names = ["m", "x_c", "z_c"] + (["width"] if pl.far_edge else [])

        def fn(v, pl=pl, L=L, names=names):
            r, J = res.amplitudes(pl.phi, v["m"], v["x_c"], v["z_c"], v.get("width", 0.0), pl.far_edge, g,
                                  prob.arm_shift, prob.rho)
            return L.T @ r, {n: L.T @ J[n] for n in names}
        G.add(block_factor([ov[n] for n in names], fn, 1.0, 2))
    out = gauss_newton(G, values, prob.settings.max_iterations)
    values = out.values
    names = tuple(ov)
    cov = joint_covariance(out.linearized, list(ov.values()))["__all__"]
    mean = np.array([read(values, v) for v in ov.values()])
    uniform = _uniform_in_params(prob, pooled, cov_phi, uniform_phi, dict(zip(names, mean)), cov, names)
    nuisance, noise = {}, {}
    for gp in gauge_posts.values():
        nuisance.update(gp.nuisance)
        noise.update(gp.noise)
    post = Posterior(names=names, mean=mean, cov=cov, identified=prob.identified, x_c_source=prob.x_c_source,
                     nuisance=nuisance, noise=noise, iterations=out.iterations, converged=out.converged,
                     near_defined=prob.near_defined, uniform=uniform)
    return post, pooled


def _edge_range_rows(prob: ObjectProblem, pooled: list[Pooled], m: float):
    """Per edge, phi's covariance [N m]^2 and uniform rows [N m]. Over the edge radius's range
    the contact's inset (the arm's shift) and the rounding's centre move with the radius: the same
    u, so their effect on (A, B) at the initial mass m joins the edge's uniform row (the last
    one; stage 1 measured the data's part). A fixed edge's inset range adds a row of its own to
    every edge, last (one u for all: _uniform_in_params sums them)."""
    covs, uniforms = [pl.cov for pl in pooled], [pl.uniform for pl in pooled]
    rng = prob.settings.edge_radius_range_m
    if rng is not None and rng[1] > rng[0]:
        rho_top, shift_top = edge_geometry(dataclasses.replace(prob.settings, edge_radius_range_m=(rng[1], rng[1])))
        d_inset, d_rho = prob.arm_shift - shift_top, rho_top - prob.rho  # at the range's top less at its middle
        for k, pl in enumerate(pooled):
            u = np.array(pl.uniform, float)
            if not len(u):  # trials declaring different ranges: no common row to join
                u = np.zeros((1, 2))
            old = u[-1].copy()
            u[-1] += prob.gravity * m * np.array([d_inset, d_rho])  # read as larger A and B
            covs[k] = covs[k] + (np.outer(u[-1], u[-1]) - np.outer(old, old)) / 3.0
            uniforms[k] = u
    ins = prob.settings.edge_inset_range_m
    if ins is not None and ins[1] > ins[0]:  # a fixed edge's inset: its own u, A alone
        row = prob.gravity * m * np.array([0.5 * (ins[1] - ins[0]), 0.0])
        for k in range(len(pooled)):
            u = np.array(uniforms[k], float).reshape(-1, 2)
            uniforms[k] = np.vstack([u, row])
            covs[k] = covs[k] + np.outer(row, row) / 3.0
    return covs, uniforms


def _uniform_in_params(prob: ObjectProblem, pooled: list[Pooled], cov_phi: list[np.ndarray],
                       uniform_phi: list[np.ndarray], v: dict, cov: np.ndarray, names: tuple) -> np.ndarray:
    """The pooled amplitudes' uniform rows d carried to the object's variables: the solve's
    estimate moves by cov J' W d when phi moves by d (J the amplitude factor's Jacobian, W its
    information), since cov is the inverse of the whole information."""
    ins = prob.settings.edge_inset_range_m
    shared = ins is not None and ins[1] > ins[0]  # the inset's row (every edge's last): one u for all
    rows, inset = [], np.zeros(len(names))
    for pl, C, U in zip(pooled, cov_phi, uniform_phi):
        if not len(U):
            continue
        _, J = res.amplitudes(pl.phi, v["m"], v["x_c"], v["z_c"], v.get("width", 0.0), pl.far_edge, prob.gravity,
                              prob.arm_shift, prob.rho)
        Jf = np.column_stack([J[n][:, 0] if n in J else np.zeros(2) for n in names])
        K = cov @ Jf.T @ np.linalg.inv(C)
        rows += [K @ d for d in (U[:-1] if shared else U)]
        if shared:
            inset += K @ U[-1]
    if shared:
        rows.append(inset)
    return np.array(rows).reshape(-1, len(names))


def _initial(prob: ObjectProblem, pooled: list[Pooled], ov: dict) -> gtsam.Values:
    g = prob.gravity
    near = next((p.phi for p in pooled if not p.far_edge), None)
    far = next((p.phi for p in pooled if p.far_edge), None)
    gauge_x, gauge_w = prob._gauge_x_c_width()
    if prob.two_pivots:
        mg = (near[0] + far[0]) / prob.priors.width.mean
        x_c = near[0] / mg
    else:
        x_c = gauge_x if gauge_x is not None else prob.priors.x_c.mean
        w = gauge_w if gauge_w is not None else (prob.priors.width.mean if prob.priors.width is not None else None)
        mg = near[0] / x_c if near is not None else far[0] / (w - x_c)
    mg = max(mg, 1e-9)
    B = (near if near is not None else far)[1]
    v = gtsam.Values()
    v.insert(ov["m"].key, float(mg / g))
    v.insert(ov["x_c"].key, float(x_c))
    v.insert(ov["z_c"].key, float(max(B / mg + prob.rho, 1e-3)))
    if "mu_t" in ov:
        sm = prob.slip
        v.insert(ov["mu_t"].key, float(sm.f_t / (mg + sm.f_down)))
    if "width" in ov:
        w = gauge_w if gauge_w is not None else (prob.priors.width.mean if prob.priors.width is not None
                                                 else far[0] / mg + x_c)
        v.insert(ov["width"].key, float(w))
    return v


def between_trial_sd(post: Posterior, pooled: list[Pooled], slip) -> dict:
    """The trials' scatter beyond their own covariances, per parameter (x_c held), by the delta
    method at the fused estimate: {m, z_c, theta_star, mu_t} for the near edge (else the far)."""
    if not pooled or not post.identified:
        return {}
    pl = next((p for p in pooled if not p.far_edge), pooled[0])
    if pl.k < 2:
        return {}
    v = dict(zip(post.names, post.mean))
    A, B = pl.phi
    x_arm = v["width"] - v["x_c"] if pl.far_edge else v["x_c"]
    gx = A / v["m"] / x_arm  # gravity
    grads = {"m": np.array([1 / (gx * x_arm), 0.0]),
             "z_c": np.array([-B * x_arm / A ** 2, x_arm / A]),
             "theta_star": np.array([B, -A]) / (A * A + B * B)}
    out = {k: float(math.sqrt(max(gr @ pl.between @ gr, 0.0))) for k, gr in grads.items()}
    if slip is not None and "mu_t" in v:
        out["mu_t"] = abs(v["mu_t"] * gx / (v["m"] * gx + slip.f_down)) * out["m"]
    return out
