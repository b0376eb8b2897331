"""Independent pure-numpy reference for MATLAB's discrete Mamdani evaluation.

Written from the MATLAB Fuzzy Logic Toolbox definitions (``trimf.m`` ...
``pimf.m``, ``defuzz.m``, ``evalfis`` / ``fis.c``), not from velogym's Rust
code, and standalone: it imports nothing from velogym.

Semantics reproduced
--------------------
* Membership functions exactly as the toolbox's ``.m`` files define them,
  including degenerate parameters (``a == b`` in trimf/trapmf, ``a >= b`` in
  smf/zmf).
* Rule firing: each antecedent's degree (don't care = 1 for AND, 0 for OR;
  ``-k`` = NOT MF k = ``1 - mu``), folded left to right with the AND (min,
  prod) or OR (max, probor) method, times the rule weight.
* If the firing strengths sum to zero, every output is the middle of its
  range ("no rule fired").
* Output sets sampled on ``np.linspace(lo, hi, n_points)``; implication
  (min, prod) of the strength on each consequent (0 = none, ``-k`` = NOT);
  aggregation over the rules in rule order (max, sum, probor).
* Defuzzification as ``defuzz.m``: centroid ``sum(mu*x)/sum(mu)``; bisector =
  first sample whose running sum reaches half the total; mom = mean of the
  maximising samples; som / lom = maximising sample of smallest / largest
  ``|x|`` (first on ties). An all-zero aggregated set gives the midpoint.

Usage
-----
``evaluate(fis, inputs, n_points=101)`` takes ``.fis`` text or the dict from
``parse_fis`` and returns a numpy array of outputs; ``evaluate_detailed``
also returns the per-output "no rule fired" flags.

``python tests/fuzzy_reference.py --write-cases`` regenerates
``tests/data/synthetic.fis`` and ``tests/data/fuzzy_cases.json``;
``--check-skfuzzy`` compares the membership functions with scikit-fuzzy.
"""

from __future__ import annotations

import argparse
import copy
import itertools
import json
import pathlib
import re

import numpy as np

# ----------------------------------------------------------------------------
# Membership functions (MATLAB *.m definitions, vectorised)
# ----------------------------------------------------------------------------


def trimf(x, params):
    """MATLAB trimf.m: triangle with feet a, c and peak b."""
    a, b, c = params
    x = np.asarray(x, dtype=float)
    y = np.zeros_like(x)
    if a != b:
        idx = (a < x) & (x < b)
        y[idx] = (x[idx] - a) / (b - a)
    if b != c:
        idx = (b < x) & (x < c)
        y[idx] = (c - x[idx]) / (c - b)
    y[x == b] = 1.0
    return y


def trapmf(x, params):
    """MATLAB trapmf.m: min of a rising and a falling edge."""
    a, b, c, d = params
    x = np.asarray(x, dtype=float)
    y1 = np.zeros_like(x)
    y2 = np.zeros_like(x)
    y1[x >= b] = 1.0
    y1[x < a] = 0.0
    if a != b:
        idx = (a <= x) & (x < b)
        y1[idx] = (x[idx] - a) / (b - a)
    y2[x <= c] = 1.0
    y2[x > d] = 0.0
    if c != d:
        idx = (c < x) & (x <= d)
        y2[idx] = (d - x[idx]) / (d - c)
    return np.minimum(y1, y2)


def gaussmf(x, params):
    """MATLAB gaussmf.m: exp(-(x-c)^2 / (2 sigma^2))."""
    sigma, c = params
    x = np.asarray(x, dtype=float)
    return np.exp(-((x - c) ** 2) / (2 * sigma**2))


def gauss2mf(x, params):
    """MATLAB gauss2mf.m: left Gaussian for x <= c1, right one for x >= c2."""
    s1, c1, s2, c2 = params
    x = np.asarray(x, dtype=float)
    left = np.where(x <= c1, np.exp(-((x - c1) ** 2) / (2 * s1**2)), 1.0)
    right = np.where(x >= c2, np.exp(-((x - c2) ** 2) / (2 * s2**2)), 1.0)
    return left * right


def gbellmf(x, params):
    """MATLAB gbellmf.m: 1 / (1 + ((x-c)/a)^2^b)."""
    a, b, c = params
    x = np.asarray(x, dtype=float)
    with np.errstate(divide="ignore", over="ignore"):
        tmp = ((x - c) / a) ** 2
        return 1.0 / (1.0 + tmp**b)


def sigmf(x, params):
    """MATLAB sigmf.m: 1 / (1 + exp(-a (x - c)))."""
    a, c = params
    x = np.asarray(x, dtype=float)
    with np.errstate(over="ignore"):
        return 1.0 / (1.0 + np.exp(-a * (x - c)))


def dsigmf(x, params):
    """MATLAB dsigmf.m: |sigmf(x,[a1 c1]) - sigmf(x,[a2 c2])|."""
    a1, c1, a2, c2 = params
    return np.abs(sigmf(x, (a1, c1)) - sigmf(x, (a2, c2)))


def psigmf(x, params):
    """MATLAB psigmf.m: sigmf(x,[a1 c1]) * sigmf(x,[a2 c2])."""
    a1, c1, a2, c2 = params
    return sigmf(x, (a1, c1)) * sigmf(x, (a2, c2))


def smf(x, params):
    """MATLAB smf.m: S-curve, 0 below x0, 1 above x1, quadratic in between."""
    x0, x1 = params
    x = np.asarray(x, dtype=float)
    if x0 >= x1:
        return (x >= (x0 + x1) / 2).astype(float)
    y = np.zeros_like(x)
    mid = (x0 + x1) / 2
    idx = (x0 < x) & (x <= mid)
    y[idx] = 2 * ((x[idx] - x0) / (x1 - x0)) ** 2
    idx = (mid < x) & (x <= x1)
    y[idx] = 1 - 2 * ((x1 - x[idx]) / (x1 - x0)) ** 2
    y[x1 <= x] = 1.0
    return y


def zmf(x, params):
    """MATLAB zmf.m: Z-curve, 1 below x0, 0 above x1, quadratic in between."""
    x0, x1 = params
    x = np.asarray(x, dtype=float)
    if x0 >= x1:
        return (x <= (x0 + x1) / 2).astype(float)
    y = np.ones_like(x)
    mid = (x0 + x1) / 2
    idx = (x0 < x) & (x <= mid)
    y[idx] = 1 - 2 * ((x[idx] - x0) / (x1 - x0)) ** 2
    idx = (mid < x) & (x <= x1)
    y[idx] = 2 * ((x1 - x[idx]) / (x1 - x0)) ** 2
    y[x1 <= x] = 0.0
    return y


def pimf(x, params):
    """MATLAB pimf.m: smf(x,[a b]) .* zmf(x,[c d])."""
    a, b, c, d = params
    return smf(x, (a, b)) * zmf(x, (c, d))


MF_FUNCTIONS = {
    "trimf": (trimf, 3),
    "trapmf": (trapmf, 4),
    "gaussmf": (gaussmf, 2),
    "gauss2mf": (gauss2mf, 4),
    "gbellmf": (gbellmf, 3),
    "sigmf": (sigmf, 2),
    "dsigmf": (dsigmf, 4),
    "psigmf": (psigmf, 4),
    "smf": (smf, 2),
    "zmf": (zmf, 2),
    "pimf": (pimf, 4),
}


# Test-case generation only: when set to (rng, eps), every membership degree
# strictly between 0 and 1 is shrunk by a random relative amount < eps, to
# find cases whose result hinges on last-bit rounding (see _well_conditioned).
_JITTER = None


def mf_eval(mf, x):
    """Degree(s) of x for an MF dict {'type', 'params'}."""
    fn, _ = MF_FUNCTIONS[mf["type"]]
    y = fn(x, mf["params"])
    if _JITTER is not None:
        rng, eps = _JITTER
        inside = (y > 0) & (y < 1)
        y = np.where(inside, y * (1 - eps * rng.random(np.shape(y))), y)
    return y


# ----------------------------------------------------------------------------
# .fis parsing (MATLAB readfis layout)
# ----------------------------------------------------------------------------

_SECTION = re.compile(r"^\[(System|Input\d+|Output\d+|Rules)\]$")
_MF = re.compile(r"^'([^']*)'\s*:\s*'([^']*)'\s*,\s*\[([^\]]*)\]$")
_RULE = re.compile(r"^([-\d\s]+),([-\d\s]+)\(([^)]*)\)\s*:\s*(\d+)$")


def _numbers(text):
    return [float(t) for t in re.split(r"[\s,]+", text.strip()) if t]


def parse_fis(text):
    """Parse MATLAB .fis text into a plain dict (Mamdani only)."""
    sections = {}
    order = []
    current = None
    for raw in text.splitlines():
        line = raw.strip()
        if not line or line.startswith("%"):
            continue
        m = _SECTION.match(line)
        if m:
            current = m.group(1)
            order.append(current)
            sections[current] = []
            continue
        if current is None:
            raise ValueError(f"content before [System]: {line!r}")
        sections[current].append(line)

    def kv(name):
        out = {}
        for line in sections[name]:
            key, _, value = line.partition("=")
            out[key.strip()] = value.strip()
        return out

    def unquote(v):
        assert v.startswith("'") and v.endswith("'"), v
        return v[1:-1]

    system = kv("System")
    if unquote(system["Type"]) != "mamdani":
        raise ValueError("only Mamdani systems are supported")
    fis = {
        "name": unquote(system["Name"]),
        "and_method": unquote(system["AndMethod"]),
        "or_method": unquote(system["OrMethod"]),
        "imp_method": unquote(system["ImpMethod"]),
        "agg_method": unquote(system["AggMethod"]),
        "defuzz_method": unquote(system["DefuzzMethod"]),
        "inputs": [],
        "outputs": [],
        "rules": [],
    }
    for kind, count_key in (("Input", "NumInputs"), ("Output", "NumOutputs")):
        for i in range(1, int(system[count_key]) + 1):
            sec = kv(f"{kind}{i}")
            mfs = []
            for k in range(1, int(sec["NumMFs"]) + 1):
                m = _MF.match(sec[f"MF{k}"])
                if not m:
                    raise ValueError(f"bad MF line {sec[f'MF{k}']!r}")
                name, mftype, params = m.groups()
                params = _numbers(params)
                if len(params) != MF_FUNCTIONS[mftype][1]:
                    raise ValueError(f"{mftype} needs {MF_FUNCTIONS[mftype][1]} params")
                mfs.append({"name": name, "type": mftype, "params": params})
            fis["inputs" if kind == "Input" else "outputs"].append(
                {"name": unquote(sec["Name"]), "range": _numbers(sec["Range"][1:-1]), "mfs": mfs}
            )
    for line in sections.get("Rules", []):
        m = _RULE.match(line)
        if not m:
            raise ValueError(f"bad rule line {line!r}")
        ants, cons, weight, conn = m.groups()
        fis["rules"].append(
            {
                "antecedents": [int(t) for t in ants.split()],
                "consequents": [int(t) for t in cons.split()],
                "weight": float(weight),
                "connection": int(conn),
            }
        )
    if len(fis["rules"]) != int(system["NumRules"]):
        raise ValueError("NumRules does not match the rule lines")
    return fis


# ----------------------------------------------------------------------------
# Operators and defuzzification
# ----------------------------------------------------------------------------


def _probor(a, b):
    return a + b - a * b


_AND = {"min": np.minimum, "prod": np.multiply}
_OR = {"max": np.maximum, "probor": _probor}
_IMP = {"min": np.minimum, "prod": np.multiply}
_AGG = {"max": np.maximum, "sum": np.add, "probor": _probor}


def _fold(op, values):
    acc = values[0]
    for v in values[1:]:
        acc = op(acc, v)
    return acc


def defuzz(x, mf, method):
    """MATLAB defuzz.m on samples; returns None when the total area is zero."""
    x = np.asarray(x, dtype=float)
    mf = np.asarray(mf, dtype=float)
    running = np.cumsum(mf)  # sequential sums, like the toolbox's C loop
    total = running[-1]
    if total == 0:
        return None
    if method == "centroid":
        return float(np.cumsum(mf * x)[-1] / total)
    if method == "bisector":
        k = int(np.nonzero(running >= total / 2)[0][0])
        return float(x[k])
    at_max = x[mf == mf.max()]
    if method == "mom":
        return float(np.mean(at_max))
    if method == "som":
        return float(at_max[np.argmin(np.abs(at_max))])
    if method == "lom":
        return float(at_max[np.argmax(np.abs(at_max))])
    raise ValueError(f"unknown defuzzification method {method!r}")


# ----------------------------------------------------------------------------
# Evaluation (MATLAB evalfis, Mamdani)
# ----------------------------------------------------------------------------


def _as_fis(fis):
    return parse_fis(fis) if isinstance(fis, str) else fis


def firing_strengths(fis, inputs):
    """Weighted firing strength of every rule."""
    fis = _as_fis(fis)
    strengths = []
    for rule in fis["rules"]:
        is_and = rule["connection"] == 1
        degrees = []
        for j, idx in enumerate(rule["antecedents"]):
            if idx == 0:
                degrees.append(1.0 if is_and else 0.0)
                continue
            mu = float(mf_eval(fis["inputs"][j]["mfs"][abs(idx) - 1], np.array([inputs[j]]))[0])
            degrees.append(1.0 - mu if idx < 0 else mu)
        op = _AND[fis["and_method"]] if is_and else _OR[fis["or_method"]]
        strengths.append(rule["weight"] * float(_fold(op, degrees)))
    return strengths


def aggregated_output(fis, inputs, output, n_points=101, strengths=None):
    """(grid, aggregated fuzzy set) of output `output`."""
    fis = _as_fis(fis)
    var = fis["outputs"][output]
    grid = np.linspace(var["range"][0], var["range"][1], n_points)
    if strengths is None:
        strengths = firing_strengths(fis, inputs)
    imp = _IMP[fis["imp_method"]]
    rule_sets = []
    for rule, w in zip(fis["rules"], strengths, strict=False):
        idx = rule["consequents"][output]
        if idx == 0:
            consequent = np.zeros(n_points)
        else:
            consequent = mf_eval(var["mfs"][abs(idx) - 1], grid)
            if idx < 0:
                consequent = 1.0 - consequent
        rule_sets.append(imp(np.full(n_points, w), consequent))
    if not rule_sets:
        return grid, np.zeros(n_points)
    return grid, _fold(_AGG[fis["agg_method"]], rule_sets)


def evaluate_detailed(fis, inputs, n_points=101):
    """{'outputs': np.ndarray, 'no_rule_fired': list[bool]}."""
    fis = _as_fis(fis)
    inputs = [float(v) for v in inputs]
    if len(inputs) != len(fis["inputs"]):
        raise ValueError("wrong number of inputs")
    if not all(np.isfinite(inputs)):
        raise ValueError("inputs must be finite")
    strengths = firing_strengths(fis, inputs)
    outputs, flags = [], []
    for o, var in enumerate(fis["outputs"]):
        mid = (var["range"][0] + var["range"][1]) / 2
        value = None
        if sum(strengths) != 0:
            grid, agg = aggregated_output(fis, inputs, o, n_points, strengths)
            value = defuzz(grid, agg, fis["defuzz_method"])
        flags.append(value is None)
        outputs.append(mid if value is None else value)
    return {"outputs": np.array(outputs), "no_rule_fired": flags}


def evaluate(fis, inputs, n_points=101):
    """Crisp outputs of a Mamdani system (MATLAB evalfis), as a numpy array."""
    return evaluate_detailed(fis, inputs, n_points)["outputs"]


# ----------------------------------------------------------------------------
# Reference-case generation
# ----------------------------------------------------------------------------

ROOT = pathlib.Path(__file__).resolve().parent.parent
DATA = ROOT / "tests" / "data"

SYNTHETIC_FIS = """[System]
Name='synthetic'
Type='mamdani'
Version=2.0
NumInputs=3
NumOutputs=2
NumRules=10
AndMethod='min'
OrMethod='max'
ImpMethod='min'
AggMethod='max'
DefuzzMethod='centroid'

[Input1]
Name='a'
Range=[-10 10]
NumMFs=4
MF1='tri':'trimf',[-10 -4 1]
MF2='trap':'trapmf',[-6 -2 2 6]
MF3='gauss':'gaussmf',[2.5 4]
MF4='gauss2':'gauss2mf',[1.5 -1 2 3]

[Input2]
Name='b'
Range=[0 1]
NumMFs=4
MF1='bell':'gbellmf',[0.2 2 0.3]
MF2='sig':'sigmf',[12 0.6]
MF3='dsig':'dsigmf',[20 0.2 20 0.7]
MF4='psig':'psigmf',[15 0.3 -15 0.8]

[Input3]
Name='c'
Range=[-5 5]
NumMFs=5
MF1='s':'smf',[-2 3]
MF2='z':'zmf',[-3 1]
MF3='pi':'pimf',[-4 -1 1 4]
MF4='leftTri':'trimf',[0 0 4]
MF5='rightTrap':'trapmf',[-5 -3 -1 -1]

[Output1]
Name='y1'
Range=[-1 1]
NumMFs=6
MF1='tri':'trimf',[-1 -0.6 -0.1]
MF2='gauss':'gaussmf',[0.2 0.3]
MF3='bell':'gbellmf',[0.25 3 0]
MF4='trap':'trapmf',[0.2 0.5 0.7 1]
MF5='s':'smf',[0.1 0.9]
MF6='z':'zmf',[-0.9 -0.2]

[Output2]
Name='y2'
Range=[0 10]
NumMFs=6
MF1='pi':'pimf',[0 2 3 5]
MF2='psig':'psigmf',[3 4 -3 7]
MF3='dsig':'dsigmf',[4 5 4 8]
MF4='gauss2':'gauss2mf',[0.8 6 1.2 7.5]
MF5='sig':'sigmf',[-2 2]
MF6='spike':'trimf',[9 10 10]

[Rules]
1 1 0, 1 2 (1) : 1
2 0 3, 2 0 (0.8) : 1
3 2 0, 4 3 (1) : 2
-4 0 1, 5 -1 (0.6) : 1
0 3 2, -3 4 (1) : 2
1 -4 5, 6 5 (0.9) : 1
4 0 -3, 0 6 (1) : 1
0 1 4, 3 1 (0.5) : 2
2 2 2, -5 2 (1) : 1
3 4 0, 2 -6 (0.7) : 2
"""

METHOD_KEYS = {
    "AndMethod": ("and_method", ["min", "prod"]),
    "OrMethod": ("or_method", ["max", "probor"]),
    "ImpMethod": ("imp_method", ["min", "prod"]),
    "AggMethod": ("agg_method", ["max", "sum", "probor"]),
    "DefuzzMethod": ("defuzz_method", ["centroid", "bisector", "mom", "som", "lom"]),
}


def _well_conditioned(fis, inputs, n_points, tol=1e-10):
    """False when a discrete choice (bisector index, argmax set) is so close
    to a tie that last-bit differences between implementations could flip it:
    either the result moves when the membership degrees are perturbed by
    ~1e-13 relative, or a running sum / near-maximum sits within 1e-10 of the
    decision threshold.

    (The sample grid is computed identically everywhere, so once the argmax
    set is robust, som/lom's |x| comparisons are too.)"""
    global _JITTER
    nominal = evaluate(fis, inputs, n_points)
    rng = np.random.default_rng(12345)
    for _ in range(4):
        _JITTER = (rng, 1e-13)
        try:
            jittered = evaluate(fis, inputs, n_points)
        finally:
            _JITTER = None
        if np.max(np.abs(jittered - nominal)) > 1e-10:
            return False
    strengths = firing_strengths(fis, inputs)
    if sum(strengths) == 0:
        return True
    for o in range(len(fis["outputs"])):
        _grid, agg = aggregated_output(fis, inputs, o, n_points, strengths)
        running = np.cumsum(agg)
        total = running[-1]
        if total == 0:
            continue
        scale = max(total, 1.0)
        method = fis["defuzz_method"]
        if method == "bisector":
            if np.any(np.abs(running - total / 2) < tol * scale):
                return False
        elif method in ("mom", "som", "lom"):
            peak = agg.max()
            near = np.abs(agg - peak) <= tol * max(peak, 1e-300)
            if np.any(near & (agg != peak)):
                return False
    return True


def _sample_inputs(rng, fis, widen=0.15):
    values = []
    for var in fis["inputs"]:
        lo, hi = var["range"]
        pad = widen * (hi - lo)
        values.append(float(rng.uniform(lo - pad, hi + pad)))
    return values


def _thesis_inputs(rng, name):
    """Mostly near the interesting (small-error) region, some anywhere."""
    if name == "forcecontrol":
        if rng.random() < 0.7:
            return [float(rng.uniform(-15, 15)), float(rng.uniform(-2, 2))]
        return [float(rng.uniform(-170, 170)), float(rng.uniform(-11, 11))]
    if rng.random() < 0.7:
        return [float(rng.uniform(-25, 25))]
    return [float(rng.uniform(-330, 330))]


def generate_cases(seed=20100501):
    rng = np.random.default_rng(seed)
    texts = {
        "forcecontrol": (ROOT / "baselines" / "fuzzy" / "forcecontrol.fis").read_text(),
        "gearshift": (ROOT / "baselines" / "fuzzy" / "gearshift.fis").read_text(),
        "synthetic": SYNTHETIC_FIS,
    }
    parsed = {k: parse_fis(v) for k, v in texts.items()}
    cases = []
    skipped = 0

    def add(system, fis, inputs, n_points, methods=None):
        nonlocal skipped
        if not _well_conditioned(fis, inputs, n_points):
            skipped += 1
            return False
        res = evaluate_detailed(fis, inputs, n_points)
        case = {"system": system, "n_points": n_points, "inputs": inputs}
        if methods:
            case["methods"] = methods
        case["outputs"] = [float(v) for v in res["outputs"]]
        case["no_rule_fired"] = [bool(v) for v in res["no_rule_fired"]]
        cases.append(case)
        return True

    for name in ("forcecontrol", "gearshift"):
        fixed = [[0.0, 0.0], [50.0, 0.0], [-50.0, 0.0], [0.0, 0.5], [0.0, -0.5], [200.0, 0.0]]
        if name == "gearshift":
            fixed = [[-30.0], [0.0], [30.0], [-7.0], [7.0], [-10.0], [400.0]]
        for inputs in fixed:
            add(name, parsed[name], inputs, 101)
        n = 0
        while n < 100:
            n += add(name, parsed[name], _thesis_inputs(rng, name), 101)

    points_cycle = itertools.cycle([101, 51, 201, 11])
    combos = list(itertools.product(*(v[1] for v in METHOD_KEYS.values())))
    for combo in combos:
        methods = dict(zip(METHOD_KEYS.keys(), combo, strict=False))
        fis = copy.deepcopy(parsed["synthetic"])
        for key, value in methods.items():
            fis[METHOD_KEYS[key][0]] = value
        n = 0
        while n < 3:
            n += add("synthetic", fis, _sample_inputs(rng, fis), next(points_cycle), methods)

    return {
        "description": (
            "Reference outputs of MATLAB-semantics discrete Mamdani evaluation, "
            "computed by tests/fuzzy_reference.py (independent numpy implementation). "
            "'methods' overrides the system's AndMethod/OrMethod/ImpMethod/AggMethod/DefuzzMethod."
        ),
        "seed": seed,
        "tolerance": 1e-9,
        "skipped_ill_conditioned": skipped,
        "systems": texts,
        "cases": cases,
    }


def write_cases():
    DATA.mkdir(parents=True, exist_ok=True)
    (DATA / "synthetic.fis").write_text(SYNTHETIC_FIS)
    data = generate_cases()
    with open(DATA / "fuzzy_cases.json", "w") as f:
        json.dump(data, f, indent=1)
        f.write("\n")
    print(
        f"wrote {len(data['cases'])} cases ({data['skipped_ill_conditioned']} near-tie draws skipped)"
    )


def check_against_skfuzzy():
    """Compare the MF formulas with scikit-fuzzy where the two agree in meaning."""
    import skfuzzy as fuzz

    x = np.linspace(-6, 6, 2001)
    pairs = {
        "trimf": (trimf(x, [-2, 0, 3]), fuzz.trimf(x, [-2, 0, 3])),
        "trimf a==b": (trimf(x, [0, 0, 3]), fuzz.trimf(x, [0, 0, 3])),
        "trapmf": (trapmf(x, [-4, -1, 1, 5]), fuzz.trapmf(x, [-4, -1, 1, 5])),
        "gaussmf": (gaussmf(x, [1.5, 0.5]), fuzz.gaussmf(x, 0.5, 1.5)),
        "gauss2mf": (gauss2mf(x, [1, -1, 2, 2]), fuzz.gauss2mf(x, -1, 1, 2, 2)),
        "gbellmf": (gbellmf(x, [2, 3, 0.5]), fuzz.gbellmf(x, 2, 3, 0.5)),
        "sigmf": (sigmf(x, [2, 1]), fuzz.sigmf(x, 1, 2)),
        "dsigmf": (dsigmf(x, [5, -2, 5, 2]), fuzz.dsigmf(x, -2, 5, 2, 5)),
        "psigmf": (psigmf(x, [2, -3, -5, 4]), fuzz.psigmf(x, -3, 2, 4, -5)),
        "smf": (smf(x, [-3, 4]), fuzz.smf(x, -3, 4)),
        "zmf": (zmf(x, [-3, 4]), fuzz.zmf(x, -3, 4)),
        "pimf": (pimf(x, [-5, -1, 2, 5]), fuzz.pimf(x, -5, -1, 2, 5)),
    }
    for name, (ours, theirs) in pairs.items():
        print(f"{name:12s} max |diff| = {np.max(np.abs(ours - theirs)):.3g}")


if __name__ == "__main__":
    cli = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    cli.add_argument("--write-cases", action="store_true", help="regenerate tests/data files")
    cli.add_argument("--check-skfuzzy", action="store_true", help="compare MFs with scikit-fuzzy")
    args = cli.parse_args()
    if args.check_skfuzzy:
        check_against_skfuzzy()
    if args.write_cases:
        write_cases()
    if not (args.check_skfuzzy or args.write_cases):
        cli.print_help()
