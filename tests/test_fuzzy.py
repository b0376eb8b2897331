"""velogym.fuzzy against an independent numpy implementation and scikit-fuzzy."""

import json
import pickle
from pathlib import Path

import fuzzy_reference as ref
import numpy as np
import pytest
from velogym import fuzzy

DATA = Path(__file__).parent / "data"
BASELINES = Path(__file__).resolve().parents[1] / "baselines" / "fuzzy"


def test_reference_cases_match_to_1e9():
    cases = json.loads((DATA / "fuzzy_cases.json").read_text())
    systems = {}
    checked = 0
    for case in cases["cases"]:
        text = cases["systems"][case["system"]]
        n = case.get("n_points", 101)
        key = (case["system"], json.dumps(case.get("methods", {}), sort_keys=True), n)
        if key not in systems:
            systems[key] = fuzzy.FuzzySystem(_write_methods(text, case.get("methods", {})), n)
        out, no_rule_fired = systems[key].evaluate(np.array(case["inputs"], float))
        np.testing.assert_allclose(out, case["outputs"], rtol=0, atol=1e-9)
        assert no_rule_fired == case["no_rule_fired"]
        checked += 1
    assert checked > 500


def _write_methods(text, methods):
    """The .fis text with its [System] methods replaced (keys like 'AndMethod')."""
    lines = []
    for line in text.splitlines():
        for key, value in methods.items():
            if line.startswith(key + "="):
                line = f"{key}='{value}'"
        lines.append(line)
    return "\n".join(lines) + "\n"


def test_force_controller_matches_the_reference_on_random_inputs():
    fis = fuzzy.thesis_force_controller()
    rng = np.random.default_rng(3)
    x = np.column_stack([rng.uniform(-150, 150, 400), rng.uniform(-10, 10, 400)])
    ours, _ = fis.evaluate_batch(x)
    theirs = np.array([ref.evaluate(fuzzy.FORCE_CONTROLLER_FIS, row) for row in x])
    np.testing.assert_allclose(ours, theirs, rtol=0, atol=1e-9)


def test_batch_equals_single_and_reports_bad_rows():
    fis = fuzzy.thesis_gear_shifter()
    x = np.linspace(-300, 300, 1001)[:, None]
    out, fired = fis.evaluate_batch(x)
    assert out.shape == (1001, 1) and fired.shape == (1001, 1)
    for i in range(0, 1001, 50):
        assert fis.evaluate(x[i])[0][0] == out[i, 0]
    assert fired[0, 0] and not fired[500, 0], "nothing fires at the foot of tooFast (-300)"
    bad = x.copy()
    bad[7, 0] = np.nan
    with pytest.raises(fuzzy.FuzzyError, match="row 7"):
        fis.evaluate_batch(bad)
    with pytest.raises(ValueError, match="columns"):
        fis.evaluate_batch(np.zeros((3, 2)))


def test_files_load_round_trip_and_pickle(tmp_path):
    for name, text in [("forcecontrol", fuzzy.FORCE_CONTROLLER_FIS),
                       ("gearshift", fuzzy.GEAR_SHIFTER_FIS)]:  # fmt: skip
        assert (BASELINES / f"{name}.fis").read_text() == text
        fis = fuzzy.load(BASELINES / f"{name}.fis")
        fuzzy.save(fis, tmp_path / "copy.fis")
        assert (tmp_path / "copy.fis").read_text() == text
        again = pickle.loads(pickle.dumps(fis))
        assert again.to_fis() == text and again.name == name
    fis = fuzzy.thesis_force_controller()
    assert [v["name"] for v in fis.inputs] == ["RPMerr", "RPMrate"]
    assert fis.inputs[0]["range"] == [-150.0, 150.0]
    assert fis.methods == ("min", "max", "min", "max", "centroid")
    assert len(fis.rules) == 7 and fis.rules[5] == ([3, 2], [2], 1.0, "and")


def test_malformed_fis_names_the_line():
    text = fuzzy.GEAR_SHIFTER_FIS.replace("Range=[-300 300]", "Range=[-300 oops]")
    line = next(i for i, s in enumerate(text.splitlines(), 1) if "oops" in s)
    with pytest.raises(fuzzy.FuzzyError, match=f"line {line}"):
        fuzzy.load(text)


# --- scikit-fuzzy -------------------------------------------------------------
# scikit-fuzzy's membership functions and min/max rule evaluation agree with
# MATLAB's exactly, so the aggregated output sets agree to rounding. Its
# defuzzifiers do not: its centroid and bisector integrate the piecewise-linear
# set (MATLAB sums the samples), and its som/lom pick the smallest/largest x
# (MATLAB: smallest/largest |x|). So the systems are compared through their
# aggregated sets with MATLAB's discrete defuzzification, and scikit-fuzzy's own
# centroid only to within the difference the two definitions make on 101 points.

skfuzzy = pytest.importorskip("skfuzzy")


def _skfuzzy_aggregate(spec, inputs, n_points=101):
    out = spec["outputs"][0]
    grid = np.linspace(out["range"][0], out["range"][1], n_points)
    agg = np.zeros_like(grid)
    mf = {"trimf": skfuzzy.trimf, "trapmf": skfuzzy.trapmf}
    for rule in spec["rules"]:
        degrees = []
        for var, idx, x in zip(spec["inputs"], rule["antecedents"], inputs, strict=False):
            if idx == 0:
                continue
            m = var["mfs"][abs(idx) - 1]
            universe = np.array([var["range"][0], x, var["range"][1]])
            d = skfuzzy.interp_membership(universe, mf[m["type"]](universe, m["params"]), x)
            degrees.append(1 - d if idx < 0 else d)
        strength = min(degrees) * rule["weight"]
        m = out["mfs"][rule["consequents"][0] - 1]
        agg = np.fmax(agg, np.fmin(strength, mf[m["type"]](grid, m["params"])))
    return grid, agg


@pytest.mark.parametrize("which", ["force", "shift"])
def test_thesis_systems_agree_with_scikit_fuzzy(which):
    text = fuzzy.FORCE_CONTROLLER_FIS if which == "force" else fuzzy.GEAR_SHIFTER_FIS
    spec = ref.parse_fis(text)
    fis = fuzzy.load(text)
    rng = np.random.default_rng(11)
    for _ in range(200):
        if which == "force":
            x = [rng.uniform(-40, 40), rng.uniform(-10, 10)]
        else:
            x = [rng.uniform(-40, 40)]
        grid, agg = _skfuzzy_aggregate(spec, x)
        ours = fis.evaluate(np.array(x))[0][0]
        if agg.sum() == 0:
            assert ours == pytest.approx(0.0)
            continue
        if which == "force":
            discrete = (agg * grid).sum() / agg.sum()
            assert ours == pytest.approx(discrete, abs=1e-9)
            assert ours == pytest.approx(skfuzzy.defuzz(grid, agg, "centroid"), abs=0.02)
        else:
            csum = np.cumsum(agg)
            if np.min(np.abs(csum - csum[-1] / 2)) < 1e-9:  # a tie: either side is MATLAB's
                continue
            assert ours == pytest.approx(grid[np.argmax(csum >= csum[-1] / 2)], abs=1e-9)


def test_membership_functions_agree_with_scikit_fuzzy():
    x = np.linspace(-5, 5, 201)
    pairs = [
        ("trimf", [-2, 0, 3], skfuzzy.trimf(x, [-2, 0, 3])),
        ("trapmf", [-3, -1, 1, 4], skfuzzy.trapmf(x, [-3, -1, 1, 4])),
        ("gaussmf", [1.5, 0.5], skfuzzy.gaussmf(x, 0.5, 1.5)),
        ("gbellmf", [2, 3, 1], skfuzzy.gbellmf(x, 2, 3, 1)),
        ("sigmf", [2, 1], skfuzzy.sigmf(x, 1, 2)),
        ("smf", [-1, 2], skfuzzy.smf(x, -1, 2)),
        ("zmf", [-1, 2], skfuzzy.zmf(x, -1, 2)),
        ("pimf", [-4, -1, 1, 3], skfuzzy.pimf(x, -4, -1, 1, 3)),
    ]
    for kind, params, expected in pairs:
        np.testing.assert_allclose(ref.mf_eval({"type": kind, "params": params}, x), expected,
                                   atol=1e-12, err_msg=kind)  # fmt: skip
