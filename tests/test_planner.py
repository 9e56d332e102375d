"""The planner (issue 5): the onset algebra against hand-worked cases, the belief and its update,
the chance-constrained press plan's coverage by Monte Carlo, infeasible cases and their reasons,
the retry schedule, the push plan and the arc trajectories."""
import math

import numpy as np
import pytest

from planner import press_model as pm
from planner.belief import Belief, after_attempt, after_push
from planner.press_planner import PlannerSettings, PressPlanner, paper_rule_forces
from planner.retry import PaperRuleSchedule, RetrySchedule, Stop

pytestmark = pytest.mark.unit

G = 9.81
# (m, x_c, mu_t, h) of the paper's objects (docs/design.md's Table 2); the press 14 mm in, mu_f 0.9
PAPER = {"box": (0.676, 0.050, 0.156, 0.300), "heart": (0.239, 0.0458, 0.256, 0.200),
         "flashlight": (0.387, 0.028, 0.240, 0.190), "monitor": (5.040, 0.060, 0.643, 0.530)}
A, MU_F = 0.014, 0.9


@pytest.fixture(scope="module")
def planner():
    return PressPlanner()


# ---- the onset algebra ----------------------------------------------------------------------
def test_box_by_hand():
    # m g x_c / h = 0.676 * 9.81 * 0.05 / 0.3 = 1.10526 N; mu_t m g = 1.03452 N
    assert pm.tip_force(0.676, 0.05, 0.3, A, 0.0) == pytest.approx(1.10526, abs=1e-5)
    assert pm.tip_force(0.676, 0.05, 0.3, A, 5.0) == pytest.approx(1.10526 + 5 * 0.014 / 0.3, abs=1e-5)
    alpha, beta = pm.slide_margin(0.676, 0.05, 0.156, 0.3, A)
    assert alpha == pytest.approx(1.03452 - 1.10526, abs=1e-5) and beta == pytest.approx(0.156 - 0.014 / 0.3)
    # unpressed, a pull would slide it (x_c > mu_t h: 0.05 > 0.0468); 0.65 N of press prevents that
    assert pm.slide_force(0.676, 0.156, 0.0) < pm.tip_force(0.676, 0.05, 0.3, A, 0.0)
    assert -alpha / beta == pytest.approx(0.07074 / 0.10933, abs=1e-3)  # 0.647 N
    # but a finger pressing that lightly slips first (mu_f F_p = 0.27 N at 0.3 N)
    assert pm.outcome(0.676, 0.05, 0.156, MU_F, 0.3, A, 0.3) == ("finger_slipped", pytest.approx(0.27))
    # the finger holds from F_p = 1.10526 / (0.9 - 0.014 / 0.3) = 1.2952 N
    assert pm.min_press_to_tip(0.676, 0.05, 0.156, MU_F, 0.3, A) == pytest.approx(1.2952, abs=1e-3)


@pytest.mark.parametrize("name", list(PAPER))
def test_paper_objects_tip_first_exactly_from_the_least_press(name):
    m, x_c, mu_t, h = PAPER[name]
    F = pm.min_press_to_tip(m, x_c, mu_t, MU_F, h, A)
    need_finger = m * G * x_c / (MU_F * h - A)  # hand-worked: mu_f F = (m g x_c + F a) / h
    need_slide = max(0.0, (m * G * x_c / h - mu_t * m * G) / (mu_t - A / h))
    assert F == pytest.approx(max(need_finger, need_slide), rel=1e-9)
    assert pm.outcome(m, x_c, mu_t, MU_F, h, A, 1.01 * F)[0] == "tipped"
    assert pm.outcome(m, x_c, mu_t, MU_F, h, A, 0.99 * F)[0] != "tipped"
    assert pm.press_needed(np.array([m]), x_c, mu_t, MU_F, h, A, 1e3)[0] == pytest.approx(F)


def test_a_far_press_on_a_low_top_can_never_stop_the_slide():
    # x_c > mu_t h and a > mu_t h: alpha < 0 and beta < 0 - no press helps
    assert pm.min_press_to_tip(1.0, 0.08, 0.2, MU_F, 0.2, 0.05) == math.inf
    assert pm.press_needed(np.array([1.0]), 0.08, 0.2, MU_F, 0.2, 0.05, 1e3)[0] == math.inf


def test_the_pull_limit_counts_in_the_press_needed():
    m, x_c, mu_t, h = PAPER["monitor"]
    F = pm.min_press_to_tip(m, x_c, mu_t, MU_F, h, A)
    pull = pm.tip_force(m, x_c, h, A, F)
    assert np.isfinite(pm.press_needed(np.array([m]), x_c, mu_t, MU_F, h, A, pull + 0.01)[0])
    assert pm.press_needed(np.array([m]), x_c, mu_t, MU_F, h, A, pull - 0.01)[0] == math.inf


# ---- the belief -----------------------------------------------------------------------------
def test_the_belief_after_the_push_keeps_mu_t_m_and_the_priors():
    b = after_push(1.03, 0.02, (0.05, 0.015), (0.1, 10.0), n=4000, seed=1)
    prod = b.mu_t * b.m * G
    assert np.mean(prod) == pytest.approx(1.03, abs=0.003) and np.std(prod) == pytest.approx(0.02, abs=0.003)
    assert b.mu_t.min() >= 0.05 and b.mu_t.max() <= 1.2 and (b.x_c > 0).all()
    assert 0.4 <= b.mu_f.min() and b.mu_f.max() <= 1.2


def test_a_slide_measures_mu_t_and_with_it_m():
    m, x_c, mu_t, h = 1.0, 0.05, 0.1, 0.3  # slides at 2 N of press: mu_t (m g + F_p) = 1.18 < 1.73 N to tip
    b = after_push(mu_t * m * G, 0.02, (0.05, 0.015), (0.1, 10.0), n=4000, seed=2)
    F = 2.0
    result, peak = pm.outcome(m, x_c, mu_t, MU_F, h, A, F)
    assert result == "table_slid" and peak == pytest.approx(0.1 * (9.81 + 2.0))
    after = after_attempt(b, result, F, peak, h, A, force_sd_N=0.01)
    assert b.sd()[2] > 0.1 and after.sd()[2] < 0.5 * b.sd()[2]  # mu_t narrowed
    assert abs(after.mean()[0] - m) < 3 * after.sd()[0] + 0.02


def test_an_outcome_no_sample_explains_is_an_error():
    b = Belief(np.array([[1.0, 0.05, 0.5, 0.9]]), np.array([1.0]))
    with pytest.raises(ValueError, match="excluded the truth"):
        after_attempt(b, "finger_slipped", 10.0, 9.0, 0.3, A, 0.05)  # it would tip at 1.6 N


# ---- the chance-constrained plan ------------------------------------------------------------
def _narrow_belief(m, x_c, mu_t, mu_f, rel=0.05, n=4000, seed=0):
    """A belief after Mode 2 data: each parameter known to about rel."""
    rng = np.random.default_rng(seed)
    s = np.column_stack([v * np.exp(rel * rng.standard_normal(n)) for v in (m, x_c, mu_t, mu_f)])
    return Belief(s, np.full(n, 1.0 / n))


@pytest.mark.parametrize("name", list(PAPER))
def test_a_plan_that_meets_the_target_tips_with_that_chance(planner, name):
    m, x_c, mu_t, h = PAPER[name]
    b = _narrow_belief(m, x_c, mu_t, MU_F, rel=0.15, seed=3)
    cands = [(h, A + 0.005 * i) for i in range(8)]
    plan = planner.plan(b, cands)
    assert plan.feasible and plan.meets_target, plan
    assert plan.solver_status == "Solve_Succeeded"
    assert planner.s.press_min_N <= plan.press_N <= planner.s.press_max_N
    assert plan.press_N * plan.a <= planner.s.moment_max_Nm + 1e-9
    # Monte Carlo: objects drawn from the same belief (fresh draws), the analytic outcome
    truths = _narrow_belief(m, x_c, mu_t, MU_F, rel=0.15, n=3000, seed=4).samples
    psi = plan.pull_angle_rad
    tipped = [pm.outcome(*t, plan.h, plan.a, plan.press_N, psi=psi)[0] == "tipped" and
              pm.tip_force(t[0], t[1], plan.h, plan.a, plan.press_N, psi=psi) <= planner.s.pull_max_N for t in truths]
    assert np.mean(tipped) >= 1 - planner.s.epsilon - 0.01, np.mean(tipped)


def test_the_plan_uses_less_press_when_the_object_is_better_known(planner):
    m, x_c, mu_t, h = PAPER["monitor"]
    cands = [(h, A)]
    loose = planner.plan(_narrow_belief(m, x_c, mu_t, MU_F, rel=0.2, seed=5), cands)
    tight = planner.plan(_narrow_belief(m, x_c, mu_t, MU_F, rel=0.03, seed=5), cands)
    need = pm.min_press_to_tip(m, x_c, mu_t, MU_F, h, A, psi=tight.pull_angle_rad)
    assert need < tight.press_N < loose.press_N


def test_the_pull_is_horizontal_unless_the_controller_may_tilt_it(planner):
    m, x_c, mu_t, h = PAPER["box"]
    b = _narrow_belief(m, x_c, mu_t, MU_F, rel=0.1, seed=9)
    fixed = planner.plan(b, [(h, A)])
    assert fixed.pull_angle_rad == 0.0  # the admittance holds the vertical force at the press
    free = PressPlanner(PlannerSettings(pull_turn_deg=15.0)).plan(b, [(h, A)])
    assert abs(free.pull_angle_rad) <= math.radians(15.0) + 1e-9
    assert free.meets_target and free.p_tip >= 0.95


def test_no_press_can_stop_a_slide_the_reason_says_so(planner):
    # a low, wide object on a slippery table: x_c 0.1 > mu_t h = 0.02, every press point a > mu_t h
    b = _narrow_belief(1.0, 0.10, 0.1, MU_F, rel=0.05, seed=6)
    plan = planner.plan(b, [(0.2, 0.03 + 0.01 * i) for i in range(4)])
    assert not plan.feasible and not plan.meets_target
    assert plan.reasons and plan.reasons[0].startswith("table_slide") and "nearer the edge" in plan.reasons[0]


def test_a_force_limit_too_low_for_the_finger_the_reason_says_so():
    low = PressPlanner(PlannerSettings(press_max_N=3.0))
    m, x_c, mu_t, h = PAPER["monitor"]  # needs ~6.4 N for mu_f 0.9
    plan = low.plan(_narrow_belief(m, x_c, mu_t, MU_F, rel=0.03, seed=7), [(h, A)])
    assert not plan.feasible and plan.reasons[0].startswith("finger_slip") and "F_max 3 N" in plan.reasons[0]
    assert low.plan(_narrow_belief(m, x_c, mu_t, MU_F, rel=0.03, seed=7), []).reasons[0].startswith("no press candidates")


# ---- the retry schedule ---------------------------------------------------------------------
def test_retries_learn_from_a_failure_and_stop_when_tipped(planner):
    m, x_c, mu_t, h = PAPER["heart"]
    mu_f = 0.45  # a slippery finger the prior does not expect
    b = after_push(mu_t * m * G, 0.01, (0.05, 0.02), (0.05, 3.0), n=4000, seed=8)
    sched = RetrySchedule(planner, b, [(h, A + 0.005 * i) for i in range(6)], force_sd_N=0.05)
    results = []
    while not isinstance(step := sched.next(), Stop):
        result, peak = pm.outcome(m, x_c, mu_t, mu_f, step.h, step.a, step.press_N, psi=step.pull_angle_rad)
        results.append((result, round(step.press_N, 2)))
        sched.record(step, result, peak)
    assert step.reason == "tipped" and len(results) <= 3, results
    assert all(f <= planner.s.press_max_N for _, f in results)
    with pytest.raises(ValueError, match="result must be one of"):
        sched.record(sched.history[-1][0], "fell over", 1.0)


def test_the_paper_rule_is_5_N_times_1_25():
    g = paper_rule_forces()
    assert [round(next(g), 4) for _ in range(4)] == [5.0, 6.25, 7.8125, 9.7656]


def _run(sched, obj, mu_f):
    m, x_c, mu_t, h = obj
    presses = []
    while not isinstance(step := sched.next(), Stop):
        result, peak = pm.outcome(m, x_c, mu_t, mu_f, step.h, step.a, step.press_N, psi=step.pull_angle_rad)
        presses.append((round(step.press_N, 4), step.a, result))
        sched.record(step, result, peak)
    return presses, step


def test_the_paper_rule_schedule_presses_5_N_up_by_1_25_at_the_nearest_point_until_it_tips(planner):
    m, x_c, mu_t, h = PAPER["heart"]
    b = after_push(mu_t * m * G, 0.01, (0.05, 0.02), (0.05, 3.0), n=2000, seed=8, mu_f_range=(0.1, 1.2))
    presses, stop = _run(PaperRuleSchedule(planner, b, [(h, A + 0.005 * i) for i in range(6)]), PAPER["heart"], 0.15)
    assert stop.reason == "tipped" and len(presses) >= 2  # a slippery finger: the first 5 N slips
    assert [p for p, _, _ in presses] == [round(5 * 1.25 ** k, 4) for k in range(len(presses))]
    assert {a for _, a, _ in presses} == {A} and presses[-1][2] == "tipped"
    assert all(r != "tipped" for _, _, r in presses[:-1])


def test_the_paper_rule_stops_where_its_next_press_is_beyond_f_max_and_counts_it(planner):
    m, x_c, mu_t, h = PAPER["monitor"]
    b = after_push(mu_t * m * G, 0.05, (0.06, 0.02), (0.5, 10.0), n=2000, seed=3, mu_f_range=(0.1, 1.2))
    sched = PaperRuleSchedule(planner, b, [(h, A)])
    presses, stop = _run(sched, PAPER["monitor"], 0.2)  # a finger too slippery for any press within 30 N
    assert [p for p, _, _ in presses] == [round(5 * 1.25 ** k, 4) for k in range(9)]  # 5 ... 29.8 N, all made
    assert max(p for p, _, _ in presses) <= planner.s.press_max_N
    assert sched.violations == 1 and "asks for 37.3 N" in stop.reason and "F_max 30 N" in stop.reason


def test_the_paper_rule_goes_on_past_an_attempt_its_belief_cannot_explain(planner):
    m, x_c, mu_t, h = PAPER["heart"]
    b = after_push(mu_t * m * G, 0.01, (0.05, 0.02), (0.05, 3.0), n=2000, seed=8)  # mu_f prior 0.4-1.2
    sched = PaperRuleSchedule(planner, b, [(h, A)])
    presses, stop = _run(sched, PAPER["heart"], 0.15)  # a finger slipperier than the belief allows
    assert sched.stale and stop.reason == "tipped" and len(presses) == len(sched.history) >= 2
    with pytest.raises(ValueError, match="result must be one of"):
        sched.record(sched.history[-1][0], "fell over", 1.0)


def test_the_planner_stops_an_edge_its_belief_cannot_explain_instead_of_failing(planner):
    m, x_c, mu_t, h = PAPER["heart"]
    b = after_push(mu_t * m * G, 0.01, (0.05, 0.02), (0.05, 3.0), n=2000, seed=8)  # mu_f prior 0.4-1.2
    sched = RetrySchedule(planner, b, [(h, A)])
    presses, stop = _run(sched, PAPER["heart"], 0.15)  # a finger slipperier than the belief allows
    assert presses and presses[-1][2] == "finger_slipped" and sched.belief is b  # the belief it had
    assert "belief cannot explain attempt" in stop.reason and "finger_slipped" in stop.reason, stop.reason


def test_the_paper_rule_stops_at_the_top_face_s_moment_bound_far_from_the_edge(planner):
    b = after_push(1.0, 0.01, (0.05, 0.02), (0.05, 3.0), n=500, seed=1)
    sched = PaperRuleSchedule(planner, b, [(0.2, 0.1)])  # 1.5 N m at 0.1 m: 15 N, under F_max's 30
    sched.history = [(None, "finger_slipped", 0.0)] * 5  # five presses made: 5 ... 12.2 N
    stop = sched.next()
    assert isinstance(stop, Stop) and "asks for 15.3 N" in stop.reason and "limit 15.0 N" in stop.reason
    assert sched.violations == 1


def test_the_paper_rule_at_a_press_point_on_the_edge_is_held_by_f_max_alone(planner):
    b = after_push(1.0, 0.01, (0.05, 0.02), (0.05, 3.0), n=500, seed=1)
    plan = PaperRuleSchedule(planner, b, [(0.2, 0.0)]).next()
    assert plan.press_N == 5.0 and plan.a == 0.0


def test_the_problem_s_margins_are_the_onset_model_multiplied_out():
    # the casadi problem's coefficients over phi, evaluated numerically, against press_model's
    # margins times their (positive) denominators, at and away from a horizontal pull
    rng = np.random.default_rng(10)
    b = _narrow_belief(0.7, 0.05, 0.2, 0.8, rel=0.3, n=50, seed=10)
    phi = PressPlanner.phi(b)
    for psi in (0.0, 0.05, -0.2, 0.3):
        F, h, a = float(rng.uniform(1, 20)), 0.3, 0.02
        c_slide, c_finger, c_pull = PressPlanner.features(F, psi, h, a, (0.0, 0.0, 0.0), 40.0)
        L = h * math.cos(psi) + a * math.sin(psi)
        al, be = pm.slide_margin(b.m, b.x_c, b.mu_t, h, a, G, psi)
        np.testing.assert_allclose(phi @ c_slide, (al + be * F) * L * (math.cos(psi) + b.mu_t * math.sin(psi)),
                                   rtol=1e-10, atol=1e-12)
        al, be = pm.finger_margin(b.m, b.x_c, b.mu_f, h, a, G, psi)
        np.testing.assert_allclose(phi @ c_finger, (al + be * F) * L * (math.cos(psi) + b.mu_f * math.sin(psi)),
                                   rtol=1e-10, atol=1e-12)
        al, be = pm.pull_margin(b.m, b.x_c, h, a, 40.0, G, psi)
        np.testing.assert_allclose(phi @ c_pull, (al + be * F) * L, rtol=1e-10, atol=1e-12)


# ---- review cases -----------------------------------------------------------------------------
def test_after_failures_the_belief_is_the_posterior_many_samples_wide():
    # a finger slip, then a table slide, of a heavy object; against importance sampling of 300k
    # prior draws conditioned on the same two attempts
    o = dict(m=5.8, x_c=0.047, mu_t=0.128, mu_f=0.6, h=0.3)
    slip = o["mu_t"] * o["m"] * G
    prior = dict(slip_force_N=slip, slip_force_sd_N=0.02 * slip, x_c=(0.06, 0.035), m_range=(0.5, 50.0),
                 mu_f_range=(0.3, 1.3))
    b, ref = after_push(**prior, n=4000, seed=1), after_push(**prior, n=300000, seed=2)
    for F in (8.0, 20.0):
        result, peak = pm.outcome(o["m"], o["x_c"], o["mu_t"], o["mu_f"], o["h"], A, F)
        b = after_attempt(b, result, F, peak, o["h"], A, 0.05, seed=3)
    assert [t.result for t in b.attempts] == ["finger_slipped", "table_slid"]
    lw = sum(t.log_likelihood(ref.samples, G) for t in b.attempts)
    w = np.exp(lw - lw[np.isfinite(lw)].max())
    w /= w.sum()
    mean_ref = w @ ref.samples
    sd_ref = np.sqrt(w @ (ref.samples - mean_ref) ** 2)
    assert np.all(np.abs(b.mean() - mean_ref) < 0.25 * sd_ref + 1e-9), (b.mean(), mean_ref, sd_ref)
    np.testing.assert_allclose(b.sd(), sd_ref, rtol=0.25)
    assert len(np.unique(b.samples[:, 0])) > 2000  # moved, not a few dozen resampled copies


def test_a_press_far_from_the_edge_can_be_too_hard():
    # x_c < mu_t h < a: the table holds under a light press, slides under a hard one
    m, x_c, mu_t, mu_f, h, a = 1.0, 0.023, 0.101, 0.9, 0.3, 0.05
    lo, hi = pm.press_interval(m, x_c, mu_t, mu_f, h, a)
    assert 0 < lo < hi < math.inf
    assert pm.outcome(m, x_c, mu_t, mu_f, h, a, 0.5 * (lo + hi))[0] == "tipped"
    assert pm.outcome(m, x_c, mu_t, mu_f, h, a, 1.05 * hi)[0] == "table_slid"
    assert pm.outcome(m, x_c, mu_t, mu_f, h, a, 0.95 * lo)[0] == "finger_slipped"
    # a slippery finger needs more press (9 N) than the table allows (3.6 N): no press works
    assert pm.min_press_to_tip(m, x_c, mu_t, 0.25, h, a) == math.inf
    assert pm.outcome(m, x_c, mu_t, 0.25, h, a, 9.56)[0] == "table_slid"


def test_outcome_and_margins_agree_with_a_tilted_pull():
    rng = np.random.default_rng(11)
    for _ in range(300):
        m, x_c, mu_t, mu_f = rng.uniform([0.1, 0.01, 0.1, 0.3], [6, 0.12, 0.8, 1.2])
        h, a, F, psi = rng.uniform(0.1, 0.5), rng.uniform(0.01, 0.08), rng.uniform(0.5, 30), rng.uniform(-0.3, 0.3)
        al_s, be_s = pm.slide_margin(m, x_c, mu_t, h, a, G, psi)
        al_f, be_f = pm.finger_margin(m, x_c, mu_f, h, a, G, psi)
        tips = min(al_s + be_s * F, al_f + be_f * F) >= 0
        assert (pm.outcome(m, x_c, mu_t, mu_f, h, a, F, G, psi)[0] == "tipped") == tips


def test_the_exact_check_finds_a_press_the_second_moment_bound_misses(planner):
    m, x_c, mu_t, h = PAPER["monitor"]
    b = _narrow_belief(m, x_c, mu_t, 0.5, rel=0.05, seed=12)
    s = b.samples.copy()
    s[:80, 3] = 50.0  # 2 % of samples with a finger that cannot slip: harmless, but a huge variance
    b = Belief(s, b.weights)
    plan = planner.plan(b, [(h, A)])
    assert plan.meets_target and plan.p_tip >= 0.95 and plan.press_N <= planner.s.press_max_N


def test_the_moment_bound_caps_a_far_press_and_candidates_are_taken_nearest_first():
    settings = PlannerSettings(moment_max_Nm=0.3)
    P = PressPlanner(settings)
    m, x_c, mu_t, h = PAPER["monitor"]
    b = _narrow_belief(m, x_c, mu_t, MU_F, rel=0.03, seed=13)
    far_first = [(h, 0.014 + 0.005 * i) for i in range(20)][::-1]  # 20, the nearest last
    plan = P.plan(b, far_first)
    assert far_first[plan.candidate][1] == plan.a and plan.a <= 0.014 + 0.005 * 15
    assert plan.press_N * plan.a <= 0.3 + 1e-9
    r = PressPlanner(PlannerSettings(moment_max_Nm=0.01)).plan(b, [(h, 0.05)])  # 0.2 N < the least press
    assert not r.feasible and r.reasons[0].startswith("moment_bound") and r.press_N is None


def test_bad_planner_input_is_a_typed_error(planner):
    from planner.press_planner import PlanError
    b = _narrow_belief(*PAPER["box"][:3], MU_F, seed=14)
    with pytest.raises(PlanError, match="press candidate 1"):
        planner.plan(b, [(0.3, A), (math.nan, A)])
    with pytest.raises(PlanError, match="sum to 1"):
        planner.plan(Belief(b.samples, 3 * b.weights), [(0.3, A)])
    with pytest.raises(PlanError, match="epsilon"):
        PressPlanner(PlannerSettings(epsilon=0.0)).plan(b, [(0.3, A)])
    with pytest.raises(ValueError, match="force_sd_N"):
        after_attempt(b, "table_slid", 1.0, 1.0, 0.3, A, 0.0)


def test_a_pull_at_its_limit_is_an_outcome_and_informs():
    m, x_c, mu_t, h = PAPER["monitor"]
    assert pm.outcome(m, x_c, mu_t, MU_F, h, A, 10.0, pull_max=3.0) == ("pull_limited", 3.0)
    b = _narrow_belief(m, x_c, mu_t, MU_F, rel=0.3, seed=15)
    after = after_attempt(b, "pull_limited", 10.0, 3.0, h, A, 0.05, pull_max_N=3.0)
    first = np.minimum(pm.tip_force(after.m, after.x_c, h, A, 10.0), pm.finger_slip_force(after.mu_f, 10.0))
    assert np.all(first >= 3.0 - 1e-9)  # the samples left hold below the limit
