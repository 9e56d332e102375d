"""Every parser against hostile input (fgtip.bench.fuzz's targets, a small budget here; the bench
runs 12000 cases): a sound result or the one-line typed error naming the file or message - never
another exception, a hang or running out of memory. Hypothesis shrinks a failure to its smallest
case."""
import time

import pytest
from hypothesis import HealthCheck, given, settings

from core.errors import TrialFormatError
from fgtip.bench import fuzz
from fgtip.bench.fuzz import TARGETS, Target, check

pytestmark = pytest.mark.unit


@pytest.mark.parametrize("target", TARGETS, ids=[t.name for t in TARGETS])
def test_every_parser_answers_hostile_input_with_its_typed_error(target, tmp_path):
    @settings(max_examples=max(10, round(60 * target.weight)), deadline=None, database=None,
              suppress_health_check=list(HealthCheck))
    @given(target.strategy())
    def answers(case):
        what = check(target, case, str(tmp_path))
        assert not what, what
    answers()


def _target(call, names=".*"):
    return Target("probe", lambda: None, lambda case, workdir: call(), lambda case, workdir: names)


def test_the_check_fails_an_untyped_error_a_second_line_and_a_message_naming_nothing(tmp_path):
    def boom():
        raise ValueError("x")

    def two_lines():
        raise TrialFormatError("a.csv: bad\nsecond line")

    assert check(_target(boom), None, str(tmp_path)).startswith("untyped ValueError")
    assert "not on one line" in check(_target(two_lines), None, str(tmp_path))
    assert "does not name" in check(_target(lambda: (_ for _ in ()).throw(TrialFormatError("bad")), "a\\.csv"), None,
                                    str(tmp_path))
    assert check(_target(lambda: (_ for _ in ()).throw(TrialFormatError("a.csv: bad")), "a\\.csv"), None,
                 str(tmp_path)) == ""


def test_the_check_stops_a_hang(tmp_path, monkeypatch):
    monkeypatch.setattr(fuzz, "HANG_S", 0.2)
    t0 = time.perf_counter()
    assert check(_target(lambda: time.sleep(5)), None, str(tmp_path)).startswith("hang")
    assert time.perf_counter() - t0 < 2.0


def test_the_bench_writes_the_issue_s_keys():
    r = fuzz.run(cases=len(TARGETS) * 4)
    assert {"cases", "failures", "hangs", "parsers"} <= set(r)
    assert r["cases"] >= len(TARGETS) * 3 and r["failures"] == 0 and r["hangs"] == 0, fuzz.report(r)
    assert [p["parser"] for p in r["parsers"]] == [t.name for t in TARGETS]


def test_the_time_shift_keeps_a_row_an_earlier_mutation_broke():
    """Two mutations of one CSV: a flipped byte, then the time shift (it crashed the generator)."""
    from fgtip.bench.fuzz import _shift_time
    assert _shift_time("1.5,2,3", 1.0) == "2.5,2,3"
    assert _shift_time(":.016000,2", 1.0) == ":.016000,2"
