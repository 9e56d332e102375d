"""A sweep's SPEC.toml: which parameters, how each is swept, the seed and the trials per case.

    [sweep]
    seed = 0            # of the Latin hypercube and of each case's session
    trials = 1          # press-and-pull trials per case
    lhs_cases = 0       # Latin-hypercube samples over the `range` parameters (0: none are ranges)
    policy = "planner"  # the press policy: planner, paper (the paper's 5 N x1.25 rule), or a list:
                        # each object under each, with the same seed

    [params]
    shape = "box"                 # fixed
    fillet_mm = [0, 10, 20]       # a grid: every value crosses every other grid's
    m = { range = [0.2, 2.0] }    # a range: drawn by the Latin hypercube

Cases are the grids' product times the hypercube's samples (or the product alone). Every
parameter of fgtip.sweep.objects.Params not given keeps its default. A case's id is a hash of its
parameters and seed, so a rerun finds the cases it has already done."""
from __future__ import annotations

import hashlib
import itertools
import json
import tomllib
from dataclasses import dataclass, field, fields

import numpy as np

from core.errors import FgtipError
from fgtip.sweep.objects import MU_F_CELL, Params

POLICIES = ("planner", "paper")


class SpecError(FgtipError):
    """A SPEC.toml that cannot be swept: one line naming the file and the key."""


@dataclass(frozen=True)
class Case:
    id: str  # 12 hex digits of the parameters' and the seed's hash (the object's), + "-paper" under the paper's rule
    params: Params
    seed: int  # the session's --seed: from the object's id, so a case keeps it whatever the spec's order
    trials: int
    policy: str = "planner"
    object: str = ""  # the object's id (params, seed, trials): the same for each policy, so are the seed and the sim's noise
    estimator: dict = field(default_factory=dict, hash=False)  # EstimatorSettings fields the session's estimator is given


@dataclass(frozen=True)
class Spec:
    path: str
    seed: int
    trials: int
    policies: tuple[str, ...]  # each object is run under each
    fixed: dict
    grids: dict  # name -> list of values
    ranges: dict  # name -> (lo, hi)
    lhs_cases: int

    def cases(self) -> list[Case]:
        from scipy.stats import qmc
        names = list(self.ranges)
        if names and self.lhs_cases > 0:
            u = qmc.LatinHypercube(d=len(names), seed=self.seed).random(self.lhs_cases)
            lo, hi = np.array([self.ranges[n] for n in names]).T
            draws = [dict(zip(names, map(float, lo + row * (hi - lo)))) for row in u]
        else:
            draws = [{}]
        grid_names = list(self.grids)
        out = []
        for combo in itertools.product(*(self.grids[n] for n in grid_names)):
            for d in draws:
                values = {**self.fixed, **dict(zip(grid_names, combo)), **d}
                p = Params(**values)
                key = json.dumps({"params": _id_params(p), "seed": self.seed, "trials": self.trials}, sort_keys=True)
                oid = hashlib.sha256(key.encode()).hexdigest()[:12]
                for policy in self.policies:  # the seed goes with the object, not the order or the policy
                    cid = oid if policy == "planner" else f"{oid}-{policy}"
                    out.append(Case(cid, p, int(oid, 16) % 2 ** 31, self.trials, policy, oid))
        return out


def _id_params(p: Params) -> dict:
    """The parameters a case's id hashes: all of them, except mu_f at the cell's own value (it
    came after the first sweeps were run: their ids, and so their results, stay valid)."""
    d = p.as_dict()
    if d["mu_f"] == MU_F_CELL:
        del d["mu_f"]
    return d


def load_spec(path: str) -> Spec:
    try:
        with open(path, "rb") as f:
            doc = tomllib.load(f)
    except OSError as e:
        raise SpecError(f"{path}: cannot read it ({e.strerror})") from None
    except tomllib.TOMLDecodeError as e:
        raise SpecError(f"{path}: not TOML ({e})") from None
    sweep = doc.get("sweep", {})
    params = doc.get("params", {})
    if not isinstance(sweep, dict) or not isinstance(params, dict):
        raise SpecError(f"{path}: [sweep] and [params] must be tables")
    unknown = set(sweep) - {"seed", "trials", "lhs_cases", "policy"}
    if unknown:
        raise SpecError(f"{path}: [sweep] {sorted(unknown)[0]}: unknown key (seed, trials, lhs_cases, policy)")

    def integer(key, default, lo):
        v = sweep.get(key, default)
        if not isinstance(v, int) or isinstance(v, bool) or v < lo:
            raise SpecError(f"{path}: [sweep] {key} = {v!r} must be an integer >= {lo}")
        return v
    seed, trials, lhs = integer("seed", 0, 0), integer("trials", 1, 1), integer("lhs_cases", 0, 0)
    policy = sweep.get("policy", "planner")
    policies = tuple(policy) if isinstance(policy, list) else (policy,)
    if (not policies or not all(isinstance(p, str) for p in policies) or len(set(policies)) != len(policies)
            or any(p not in POLICIES for p in policies)):
        raise SpecError(f"{path}: [sweep] policy = {policy!r}: one of {', '.join(POLICIES)}, or a list of them")
    known = {f.name: f.type for f in fields(Params)}
    fixed, grids, ranges = {}, {}, {}
    for name, v in params.items():
        if name not in known:
            raise SpecError(f"{path}: [params] {name}: unknown parameter (one of {', '.join(known)})")
        if isinstance(v, list):
            if not v:
                raise SpecError(f"{path}: [params] {name}: an empty grid")
            grids[name] = v
        elif isinstance(v, dict):
            r = v.get("range")
            if set(v) != {"range"} or not (isinstance(r, list) and len(r) == 2 and all(isinstance(x, (int, float)) for x in r)
                                           and r[0] < r[1]):
                raise SpecError(f"{path}: [params] {name}: expected {{ range = [lo, hi] }} with lo < hi")
            ranges[name] = (float(r[0]), float(r[1]))
        else:
            fixed[name] = v
    if ranges and lhs == 0:
        raise SpecError(f"{path}: [sweep] lhs_cases: the ranges {', '.join(ranges)} need lhs_cases > 0")
    spec = Spec(path, seed, trials, policies, fixed, grids, ranges, lhs)
    try:
        spec.cases()
    except (TypeError, ValueError) as e:
        raise SpecError(f"{path}: [params]: {e}") from None
    return spec
