"""A reduced run of the bad-input catalogue (scripts/input_catalogue.py, issue 15): an evenly
spaced sample of its cases in a worker process, none of which may hang, crash, return a
non-finite result or change its inputs; and the classifier's own checks."""

import sys
from pathlib import Path

import numpy as np
import pytest

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "scripts"))
import _catalogue_cases as cases  # noqa: E402
import input_catalogue as catalogue  # noqa: E402


def test_catalogue_is_over_a_thousand_cases_of_the_public_api():
    all_cases = cases.cases()
    assert len(all_cases) >= 1000 and len(set(all_cases)) == len(all_cases)
    assert len({c[0] for c in all_cases}) >= 50
    for name in ("GMM.fit", "HSMM.fit", "ProMP.fit", "DMP.rollout", "SEDS.fit", "lqt", "MPC.solve", "IK.step", "Reference"):
        assert name in cases.API_BY_NAME


def test_sample_has_no_hang_crash_nonfinite_or_mutation():
    all_cases = cases.cases()
    sample = [all_cases[i] for i in np.linspace(0, len(all_cases) - 1, 50).round().astype(int)]
    results = catalogue.run_cases(sample)
    assert len(results) == 50
    bad = [r for r in results if r["category"] in ("hang", "crash", "nonfinite", "mutation")]
    assert not bad, bad
    assert {r["category"] for r in results} <= {"ok", "clear", "obscure"}
    assert sum(r["category"] == "ok" for r in results) >= 5  # the valid calls and the valid variants do run


def test_classifier_sees_mutation_nonfinite_and_raw_errors():
    a = np.arange(3.0)
    before = {"x": a.copy(), "xs": [a.copy()]}
    assert catalogue._same(before, {"x": a.copy(), "xs": [a.copy()]})
    changed = a.copy()
    changed[1] = 7.0
    assert not catalogue._same(before, {"x": changed, "xs": [a.copy()]})
    assert not catalogue._same(before, {"x": a.copy(), "xs": [changed]})
    assert catalogue._all_finite({"a": np.ones(2), "b": (1.0, [2])})
    assert not catalogue._all_finite([np.ones(2), (np.array([np.inf]),)])
    try:
        np.linalg.cholesky(-np.eye(2))
    except np.linalg.LinAlgError as exc:
        assert catalogue._origin(exc).startswith("numpy/")
    assert catalogue._names_input("n_components must be an integer >= 1", "n_components")
    assert not catalogue._names_input("could not convert string to float: 'abc'", "X")


@pytest.mark.parametrize("case", [("time_weights", "T", "huge"), ("cost_to_go", "step_costs", "nan")])
def test_formerly_bad_cases_are_clear_errors(case):
    # 1e9 time steps: a 7 GiB allocation (MemoryError) before sizes were bounded; NaN step
    # costs: a silent NaN cost-to-go
    assert catalogue.classify(case)["category"] == "clear"


def test_a_dead_or_stuck_worker_is_a_crash_or_a_hang_and_is_replaced():
    results = catalogue.run_cases([("_probe_crash", "valid", "valid"), ("time_weights", "valid", "valid"),
                                   ("_probe_hang", "valid", "valid"), ("time_weights", "valid", "valid")])
    assert [r["category"] for r in results] == ["crash", "ok", "hang", "ok"]
