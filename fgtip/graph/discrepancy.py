"""Model discrepancy of one trial: what the trial itself shows of the model being wrong, as a
covariance on the amplitudes it observes, phi = (A, B) = (m g x_arm, m g h) [N m], h the CoM's
height above the centre of the edge's rounding (z_c on a sharp edge).

The moment-balance model is exact only for a rigid object on a fixed edge, a finger that turns
rigidly with it and a constant hysteresis. A real trial breaks each a little; the noise scale
fitted to the residuals does not see errors that the parameters absorb. The terms, each mapped
onto phi through the linear least-squares fit tau = A cos(theta) - B sin(theta):

- pull vs return (random): a hysteresis that changes with tilt makes the two phases' B differ;
  the model's B is their mean, so half the difference (beyond its noise) is an error of B;
- lack of fit (random): smooth structure in the residual against tilt (Legendre P2-P4 per phase,
  beyond what noise explains) is a missing term; its projection on the model is not seen, so it
  is taken as one more error of that size, with one effective sample;
- pivot (random): the arc's circle centre during the pull and during the return differ when the
  edge creeps under the press; the trial refitted about each (moment and tilt) gives two phi,
  and half their difference is an error of phi;
- vision pivot (random): the arc's pivot more than 4 vision SDs from the vision pivot (the
  arc locates the pivot far better, so only then): one of them is wrong, vision or the model
  (the object slid); half the difference of phi about each;
- skid (when the cell declares one: meta.json tool.skid_frac): a world-fixed finger's contact
  moves along the face by f r theta relative to the object, f in [lo, hi]
  (fgtip.preprocess.skid corrects the path for the middle); the spread of f is a uniform error
  of the trial (fgtip.graph.interval), taken to vary from trial to trial like the others;
- compliance (systematic, when the cell gives the pad's compliance as a range: meta.json
  tool.pad_compliance_m_per_N): the ball sits off the rigid point by the load times the
  compliance; the fit takes the middle, the range's spread (uniform) repeats in every trial (the
  same tip and object), so it does not average out when fused;
- edge radius (systematic, when the settings give the rounding of the edge as a range:
  EstimatorSettings.edge_radius_range_m): the object rolls on it; the fit takes the middle, the
  range's spread repeats in every trial (the same object) like the compliance's.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from core.models import residuals as res
from fgtip.preprocess.noise_scale import integrated_autocorrelation_time
from fgtip.preprocess.tip import PreparedTrial

# Widening is reported when a term adds this fraction of the trial's own SD of B or A.
REPORT_FRACTION = 0.25
CHI2_999 = {1: 10.83, 2: 13.82, 3: 16.27}  # chi-square quantiles at 0.999 by degrees of freedom
VISION_SD = 4.0  # the arc's pivot this many vision SDs off (the warning's): vision or the model is wrong


@dataclass(frozen=True)
class Discrepancy:
    """Extra covariance on phi = (A, B) [N m]^2 of one trial."""

    random: np.ndarray  # shape=(2, 2): differs from trial to trial
    systematic: np.ndarray  # shape=(2, 2): repeats in every trial of the cell
    parts_sd: dict  # name -> (SD of A, SD of B) [N m] of each term
    flags: tuple[str, ...] = field(default_factory=tuple)  # why the trial's intervals were widened
    # Uniform terms (fgtip.graph.interval): rows d [N m], the error d u with u ~ U(-1, 1); their
    # d d' / 3 is already in random (uniform_random) or systematic (uniform_systematic).
    uniform_random: np.ndarray = field(default_factory=lambda: np.zeros((0, 2)))
    uniform_systematic: np.ndarray = field(default_factory=lambda: np.zeros((0, 2)))


def _ls(X: np.ndarray, y: np.ndarray) -> np.ndarray:
    return np.linalg.lstsq(X, y, rcond=None)[0]


def _sd_pair(C: np.ndarray) -> tuple[float, float]:
    return float(math.sqrt(max(C[0, 0], 0.0))), float(math.sqrt(max(C[1, 1], 0.0)))


def discrepancy(p: PreparedTrial, x: dict, sigma_tau: float, phi_cov: np.ndarray,
                skid_dir: np.ndarray | None = None, compliance_dir: np.ndarray | None = None,
                rho: float = 0.0, edge_dir: np.ndarray | None = None) -> Discrepancy:
    """x: the trial's solution (m, x_c, z_c, width, b, delta, drift, offset); sigma_tau [N m]: the
    fitted noise scale (its autocorrelation time included); phi_cov: the trial's own covariance
    of (A, B), to judge what is worth reporting; skid_dir, compliance_dir, edge_dir [N m]: the
    change of phi from the middle of the declared skid range, pad compliance range or edge radius
    range (the last two the same every trial) to its top (stage 1 measures each by a second
    solve, fgtip.graph.object_stage): a uniform error d u, u ~ U(-1, 1); rho [m]: the edge
    radius the trial was fitted with (x was solved with the contact's own arm)."""
    def row(d):
        return np.zeros((0, 2)) if d is None else np.asarray(d, float).reshape(1, 2)
    u_skid, u_comp, u_edge = row(skid_dir), row(compliance_dir), row(edge_dir)
    skid_cov, compliance_cov, edge_cov = (u.T @ u / 3.0 for u in (u_skid, u_comp, u_edge))
    blk, g = p.block, p.block.gravity
    r, _ = res.tip_torque(blk, x["m"], x["x_c"], x["z_c"], x.get("width", 0.0), x["b"], x["delta"],
                          x["drift"], x["offset"], rho=rho)
    theta, _ = res.tilt(blk, x["delta"], rho)
    c, s = np.cos(theta), np.sin(theta)
    X = np.column_stack([c, -s])
    x_arm = x.get("width", 0.0) - x["x_c"] if blk.far_edge else x["x_c"]
    phi = np.array([x["m"] * g * x_arm, x["m"] * g * (x["z_c"] - rho)])  # B about the rounding's centre
    y = r + X @ phi  # the measured moment about the fitted contact, bias and hysteresis removed
    n = len(y)
    se2 = sigma_tau ** 2
    XtX_inv = np.linalg.inv(X.T @ X)
    parts: dict[str, np.ndarray] = {}

    # Each term counts only when the trial shows it beyond its noise (chi-square at p < 0.001):
    # noise alone would otherwise widen every trial by its own chance fluctuations.
    # pull vs return: an extra term sign * c * sin(theta)
    sign = blk.sign.astype(float)
    C_pr = np.zeros((2, 2))
    if p.has_return:
        Xe = np.column_stack([c, -s, sign * s])
        coef = _ls(Xe, y)
        var_c = se2 * np.linalg.inv(Xe.T @ Xe)[2, 2]
        if coef[2] ** 2 > CHI2_999[1] * var_c:
            C_pr[1, 1] = coef[2] ** 2
    parts["pull_vs_return"] = C_pr

    # lack of fit: smooth structure per phase (Legendre P2-P4 in tilt) beyond the noise
    ms, n_used = 0.0, 0
    for seg in p.segments:
        if len(seg) < 50:
            continue
        th = theta[seg]
        u = 2 * (th - th.min()) / max(np.ptp(th), 1e-9) - 1
        L = np.column_stack([np.polynomial.legendre.Legendre.basis(k)(u) for k in range(5)])
        coef = _ls(L, r[seg])
        cov_coef = se2 * np.linalg.inv(L.T @ L)[2:, 2:]
        chi2 = float(coef[2:] @ np.linalg.solve(cov_coef, coef[2:]))
        if chi2 > CHI2_999[3]:
            ms += float(np.sum((L[:, 2:] @ coef[2:]) ** 2))
        n_used += len(seg)
    s2 = ms / n_used if n_used else 0.0
    parts["lack_of_fit"] = s2 * n * XtX_inv

    # pivot: circle centres of the pull and the return arcs
    C_piv = np.zeros((2, 2))
    segs = {1: [], -1: []}
    for seg in p.segments:
        segs[int(sign[seg[0]])].append(seg)
    if segs[1] and segs[-1]:
        # each phase's pivot with the trial's arc radius held (a short arc's free circle fit is
        # ill-conditioned along the radius: a 0.03 mm spiral moves its centre by 0.7 mm)
        R_fit = float(np.linalg.norm(blk.tip_q_rest - x["delta"] - [0.0, rho]))
        centres, covs = [], []
        for k in (1, -1):
            pts = blk.tip_q[np.concatenate(segs[k])]
            ctr = np.array(x["delta"], float)
            for _ in range(5):  # Gauss-Newton on the arc residual with the radius held
                resid, J = res.arc(pts, ctr, R_fit, rho, blk.tip_q_rest)
                ctr = ctr - _ls(J["delta"], resid)
            resid, J = res.arc(pts, ctr, R_fit, rho, blk.tip_q_rest)
            Ja = J["delta"]
            kappa_a = integrated_autocorrelation_time(resid)  # the path is smoothed: correlated
            centres.append(ctr)
            covs.append(max(float(np.var(resid)), 1e-14) * kappa_a * np.linalg.inv(Ja.T @ Ja))
        half = 0.5 * (centres[0] - centres[1])
        if half @ np.linalg.solve(0.25 * (covs[0] + covs[1]), half) > CHI2_999[2]:
            # what each phase's pivot makes of the whole trial: moment and tilt about it
            fx, fz = blk.force_xz[:, 0], blk.force_xz[:, 1]
            phis = []
            for ctr in centres:
                d = ctr - x["delta"]
                th_c, _ = res.tilt(blk, ctr, rho)
                phis.append(_ls(np.column_stack([np.cos(th_c), -np.sin(th_c)]), y - d[1] * fx + d[0] * fz))
            dphi = 0.5 * (phis[0] - phis[1])
            C_piv = np.outer(dphi, dphi)
    parts["pivot"] = C_piv

    # the arc's pivot against vision's: far apart, one of them is wrong (vision, or the object slid
    # between the rest and the arc); half the difference of phi about each is an error of phi
    C_vis = np.zeros((2, 2))
    sd_v = np.array([p.pivot_sd, p.pivot_sd if p.pivot_sd_z is None else p.pivot_sd_z])
    dv = np.asarray(x["delta"], float)
    if float(np.sum((dv / sd_v) ** 2)) > VISION_SD ** 2:  # the arc is the better pivot: only far off
        fx, fz = blk.force_xz[:, 0], blk.force_xz[:, 1]
        th_v, _ = res.tilt(blk, np.zeros(2), rho)
        phi_v = _ls(np.column_stack([np.cos(th_v), -np.sin(th_v)]), y + dv[1] * fx - dv[0] * fz)
        half = 0.5 * (phi - phi_v)
        C_vis = np.outer(half, half)
    parts["vision_pivot"] = C_vis

    parts["skid"] = skid_cov
    parts["compliance"] = compliance_cov
    parts["edge_radius"] = edge_cov
    # The skid's fraction is taken to vary from trial to trial (how far a compliant pad rolls
    # depends on the press force and point, which vary): pooled like the rest, its scatter shows in
    # the trials'. A fraction shared by every trial would not average out (docs/estimation.md).
    random = parts["pull_vs_return"] + parts["lack_of_fit"] + parts["pivot"] + parts["vision_pivot"] + parts["skid"]
    own = _sd_pair(phi_cov)
    flags = []
    why = {"pull_vs_return": "pull and return disagree beyond the hysteresis model",
           "lack_of_fit": "the residual has structure against tilt (lack of fit)",
           "pivot": "the pull's and the return's arcs have different pivots (the edge crept)",
           "vision_pivot": "the arc's pivot is far from the vision pivot (vision error, or the object slid)"}
    for name, text in why.items():
        sa, sb = _sd_pair(parts[name])
        if sa > REPORT_FRACTION * own[0] or sb > REPORT_FRACTION * own[1]:
            flags.append(f"{text}: +{100 * sb / max(abs(phi[1]), 1e-12):.2f} % of m g z_c, "
                         f"+{100 * sa / max(abs(phi[0]), 1e-12):.2f} % of m g x_arm (1 SD)")
    return Discrepancy(random=random, systematic=compliance_cov + edge_cov,
                       parts_sd={k: _sd_pair(v) for k, v in parts.items()}, flags=tuple(flags),
                       uniform_random=u_skid, uniform_systematic=np.vstack([u_comp, u_edge]))
