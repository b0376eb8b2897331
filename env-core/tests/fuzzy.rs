//! Integration tests of the Mamdani engine (`velogym_core::fuzzy`):
//! membership functions, operators, defuzzifiers, `.fis` I/O, the thesis
//! systems, and agreement with the independent numpy reference
//! (`tests/fuzzy_reference.py` → `tests/data/fuzzy_cases.json`).

use std::alloc::{GlobalAlloc, Layout, System};
use std::cell::Cell;
use std::collections::HashMap;

use proptest::prelude::*;
use velogym_core::fuzzy::*;

// ---------------------------------------------------------------------------
// Allocation counting (per thread, so parallel tests do not interfere).
// ---------------------------------------------------------------------------

struct CountingAlloc;

thread_local! {
    static ALLOCATIONS: Cell<usize> = const { Cell::new(0) };
}

unsafe impl GlobalAlloc for CountingAlloc {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        let _ = ALLOCATIONS.try_with(|c| c.set(c.get() + 1));
        unsafe { System.alloc(layout) }
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        unsafe { System.dealloc(ptr, layout) }
    }
    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        let _ = ALLOCATIONS.try_with(|c| c.set(c.get() + 1));
        unsafe { System.realloc(ptr, layout, new_size) }
    }
}

#[global_allocator]
static GLOBAL: CountingAlloc = CountingAlloc;

fn allocations() -> usize {
    ALLOCATIONS.with(Cell::get)
}

// ---------------------------------------------------------------------------
// Helpers
// ---------------------------------------------------------------------------

const SYNTHETIC_FIS: &str = include_str!("../../tests/data/synthetic.fis");
const CASES_JSON: &str = include_str!("../../tests/data/fuzzy_cases.json");

fn close(a: f64, b: f64, tol: f64) -> bool {
    (a - b).abs() <= tol
}

fn mf(kind: MfKind, p: &[f64]) -> MembershipFunction {
    MembershipFunction::from_params(kind, p).expect("valid params")
}

/// Two inputs `x1`, `x2` on [0 10] with MFs low = trimf[0 0 10],
/// high = trimf[0 10 10]; output `y` on [0 10] with L = trimf[0 0 4],
/// H = trimf[6 10 10], sampled on 11 points (0, 1, …, 10).
fn small(methods: [&str; 5], rules: &[&str]) -> FuzzySystem {
    let [and, or, imp, agg, defuzz] = methods;
    let text = format!(
        "[System]\nName='small'\nType='mamdani'\nVersion=2.0\nNumInputs=2\nNumOutputs=1\nNumRules={}\n\
         AndMethod='{and}'\nOrMethod='{or}'\nImpMethod='{imp}'\nAggMethod='{agg}'\nDefuzzMethod='{defuzz}'\n\n\
         [Input1]\nName='x1'\nRange=[0 10]\nNumMFs=2\nMF1='low':'trimf',[0 0 10]\nMF2='high':'trimf',[0 10 10]\n\n\
         [Input2]\nName='x2'\nRange=[0 10]\nNumMFs=2\nMF1='low':'trimf',[0 0 10]\nMF2='high':'trimf',[0 10 10]\n\n\
         [Output1]\nName='y'\nRange=[0 10]\nNumMFs=3\nMF1='L':'trimf',[0 0 4]\nMF2='H':'trimf',[6 10 10]\n\
         MF3='between':'trimf',[0.2 0.5 0.8]\n\n[Rules]\n{}\n",
        rules.len(),
        rules.join("\n")
    );
    let spec = parse_fis(&text).expect("small system parses");
    assert_eq!(write_fis(&spec), text, "small system text is canonical");
    FuzzySystem::with_points(spec, 11).expect("small system builds")
}

const STD: [&str; 5] = ["min", "max", "min", "max", "centroid"];

fn with_defuzz(d: &str) -> [&str; 5] {
    ["min", "max", "min", "max", d]
}

fn eval1(fis: &FuzzySystem, inputs: &[f64]) -> (f64, EvalFlags) {
    let e = fis.evaluate(inputs).expect("evaluates");
    (e.outputs[0], e.flags)
}

fn line_of(text: &str, needle: &str) -> usize {
    text.lines()
        .position(|l| l.contains(needle))
        .map(|i| i + 1)
        .expect("needle present")
}

fn replace_line(text: &str, needle: &str, new: &str) -> (String, usize) {
    let n = line_of(text, needle);
    let out: Vec<&str> = text
        .lines()
        .enumerate()
        .map(|(i, l)| if i + 1 == n { new } else { l })
        .collect();
    (out.join("\n") + "\n", n)
}

// ---------------------------------------------------------------------------
// Membership functions
// ---------------------------------------------------------------------------

#[test]
fn membership_functions_match_hand_values() {
    let e = |v: f64| (-v).exp();
    let sig = |a: f64, c: f64, x: f64| 1.0 / (1.0 + (-a * (x - c)).exp());
    use MfKind::*;
    let table: &[(MfKind, &[f64], f64, f64)] = &[
        (Trimf, &[1.0, 2.0, 4.0], 1.5, 0.5),
        (Trimf, &[1.0, 2.0, 4.0], 3.0, 0.5),
        (Trimf, &[1.0, 2.0, 4.0], 2.0, 1.0),
        (Trimf, &[1.0, 2.0, 4.0], 1.0, 0.0),
        (Trimf, &[1.0, 2.0, 4.0], 4.0, 0.0),
        (Trimf, &[1.0, 2.0, 4.0], 9.0, 0.0),
        (Trimf, &[1.0, 1.0, 3.0], 1.0, 1.0),
        (Trimf, &[1.0, 1.0, 3.0], 2.0, 0.5),
        (Trimf, &[1.0, 1.0, 3.0], 0.99, 0.0),
        (Trimf, &[1.0, 3.0, 3.0], 3.0, 1.0),
        (Trimf, &[1.0, 3.0, 3.0], 2.0, 0.5),
        (Trimf, &[1.0, 3.0, 3.0], 3.01, 0.0),
        (Trimf, &[2.0, 2.0, 2.0], 2.0, 1.0),
        (Trimf, &[2.0, 2.0, 2.0], 2.1, 0.0),
        (Trapmf, &[0.0, 1.0, 2.0, 4.0], 0.5, 0.5),
        (Trapmf, &[0.0, 1.0, 2.0, 4.0], 1.5, 1.0),
        (Trapmf, &[0.0, 1.0, 2.0, 4.0], 3.0, 0.5),
        (Trapmf, &[0.0, 1.0, 2.0, 4.0], 4.0, 0.0),
        (Trapmf, &[0.0, 1.0, 2.0, 4.0], -1.0, 0.0),
        (Trapmf, &[1.0, 1.0, 2.0, 3.0], 1.0, 1.0),
        (Trapmf, &[1.0, 1.0, 2.0, 3.0], 0.999, 0.0),
        (Trapmf, &[0.0, 1.0, 2.0, 2.0], 2.0, 1.0),
        (Trapmf, &[0.0, 1.0, 2.0, 2.0], 2.001, 0.0),
        (Trapmf, &[1.0, 1.0, 1.0, 1.0], 1.0, 1.0),
        (Trapmf, &[1.0, 1.0, 1.0, 1.0], 1.1, 0.0),
        (Gaussmf, &[2.0, 1.0], 1.0, 1.0),
        (Gaussmf, &[2.0, 1.0], 3.0, e(0.5)),
        (Gaussmf, &[-2.0, 1.0], -1.0, e(0.5)),
        (Gauss2mf, &[1.0, 0.0, 2.0, 3.0], 1.5, 1.0),
        (Gauss2mf, &[1.0, 0.0, 2.0, 3.0], -1.0, e(0.5)),
        (Gauss2mf, &[1.0, 0.0, 2.0, 3.0], 5.0, e(0.5)),
        (Gauss2mf, &[1.0, 2.0, 1.0, 0.0], 1.0, e(1.0)), // c1 > c2: peak below 1
        (Gbellmf, &[2.0, 4.0, 6.0], 6.0, 1.0),
        (Gbellmf, &[2.0, 4.0, 6.0], 8.0, 0.5),
        (Gbellmf, &[2.0, 4.0, 6.0], 10.0, 1.0 / 257.0),
        (Gbellmf, &[1.0, 0.0, 0.0], 0.0, 0.5),
        (Gbellmf, &[1.0, 0.0, 0.0], 3.0, 0.5),
        (Gbellmf, &[1.0, -1.0, 0.0], 0.0, 0.0),
        (Gbellmf, &[1.0, -1.0, 0.0], 2.0, 0.8),
        (Sigmf, &[2.0, 4.0], 4.0, 0.5),
        (Sigmf, &[2.0, 4.0], 5.0, 1.0 / (1.0 + (-2.0f64).exp())),
        (Sigmf, &[0.0, 4.0], -100.0, 0.5),
        (
            Dsigmf,
            &[5.0, 2.0, 5.0, 7.0],
            4.5,
            sig(5.0, 2.0, 4.5) - sig(5.0, 7.0, 4.5),
        ),
        (
            Dsigmf,
            &[5.0, 7.0, 5.0, 2.0],
            4.5,
            sig(5.0, 2.0, 4.5) - sig(5.0, 7.0, 4.5),
        ),
        (Psigmf, &[2.0, 3.0, -5.0, 8.0], 3.0, 0.5 * sig(-5.0, 8.0, 3.0)),
        (Smf, &[1.0, 3.0], 0.0, 0.0),
        (Smf, &[1.0, 3.0], 1.0, 0.0),
        (Smf, &[1.0, 3.0], 1.5, 0.125),
        (Smf, &[1.0, 3.0], 2.0, 0.5),
        (Smf, &[1.0, 3.0], 2.5, 0.875),
        (Smf, &[1.0, 3.0], 3.0, 1.0),
        (Smf, &[3.0, 1.0], 2.0, 1.0), // a >= b: step at (a+b)/2
        (Smf, &[3.0, 1.0], 1.9, 0.0),
        (Smf, &[2.0, 2.0], 2.0, 1.0),
        (Zmf, &[1.0, 3.0], 0.0, 1.0),
        (Zmf, &[1.0, 3.0], 1.5, 0.875),
        (Zmf, &[1.0, 3.0], 2.0, 0.5),
        (Zmf, &[1.0, 3.0], 2.5, 0.125),
        (Zmf, &[1.0, 3.0], 3.0, 0.0),
        (Zmf, &[3.0, 1.0], 2.0, 1.0),
        (Zmf, &[3.0, 1.0], 2.1, 0.0),
        (Pimf, &[0.0, 2.0, 4.0, 8.0], 1.0, 0.5),
        (Pimf, &[0.0, 2.0, 4.0, 8.0], 3.0, 1.0),
        (Pimf, &[0.0, 2.0, 4.0, 8.0], 6.0, 0.5),
        (Pimf, &[0.0, 2.0, 4.0, 8.0], 8.0, 0.0),
        (Pimf, &[0.0, 2.0, 4.0, 8.0], -1.0, 0.0),
    ];
    for &(kind, params, x, want) in table {
        let got = mf(kind, params).eval(x);
        assert!(
            close(got, want, 1e-15),
            "{}({x}, {params:?}) = {got}, want {want}",
            kind.name()
        );
    }
}

#[test]
fn membership_parameters_are_validated() {
    use MfKind::*;
    for (kind, params) in [
        (Trimf, vec![2.0, 1.0, 3.0]),
        (Trapmf, vec![0.0, 2.0, 1.0, 3.0]),
        (Gaussmf, vec![0.0, 1.0]),
        (Gauss2mf, vec![1.0, 0.0, 0.0, 1.0]),
        (Gbellmf, vec![0.0, 2.0, 1.0]),
        (Sigmf, vec![f64::INFINITY, 1.0]),
        (Smf, vec![1.0]),
        (Pimf, vec![1.0, 2.0, 3.0]),
    ] {
        let err = MembershipFunction::from_params(kind, &params).expect_err("must be rejected");
        assert!(matches!(err, FuzzyError::Invalid { line: None, .. }), "{err}");
    }
}

// ---------------------------------------------------------------------------
// Operators and defuzzifiers on small systems (11-point grid 0..10)
// ---------------------------------------------------------------------------

#[test]
fn defuzzifiers_by_hand() {
    // x1 = 2.5: low = 0.75 → L clipped at 0.75; high = 0.25 → H clipped at 0.25.
    // aggregated: [.75 .75 .5 .25 0 0 0 .25 .25 .25 .25]; Σμ = 3.25, Σμx = 11.
    let rules = ["1 0, 1 (1) : 1", "2 0, 2 (1) : 1"];
    let fis = small(STD, &rules);
    let agg = fis.aggregated_output(&[2.5, 0.0], 0).expect("aggregates");
    let want = [0.75, 0.75, 0.5, 0.25, 0.0, 0.0, 0.0, 0.25, 0.25, 0.25, 0.25];
    assert_eq!(agg, want);
    assert_eq!(fis.output_grid(0).expect("grid")[10], 10.0);
    let cases = [
        ("centroid", 11.0 / 3.25),
        ("bisector", 2.0), // running 0.75, 1.5, 2.0 ≥ 1.625
        ("mom", 0.5),      // max 0.75 at x = 0 and 1
        ("som", 0.0),
        ("lom", 1.0),
    ];
    for (d, want) in cases {
        let (y, flags) = eval1(&small(with_defuzz(d), &rules), &[2.5, 0.0]);
        assert!(close(y, want, 1e-12), "{d}: {y} vs {want}");
        assert!(!flags.any_no_rule_fired());
    }
}

#[test]
fn som_and_lom_compare_magnitudes() {
    // L and H both at full strength: the maximum plateau is {0, 10}.
    // som = smallest |x| = 0, lom = largest |x| = 10, mom = 5.
    let rules = ["1 0, 1 (1) : 1", "0 1, 2 (1) : 1"];
    for (d, want) in [("som", 0.0), ("lom", 10.0), ("mom", 5.0)] {
        let (y, _) = eval1(&small(with_defuzz(d), &rules), &[0.0, 0.0]);
        assert_eq!(y, want, "{d}");
    }
}

#[test]
fn implication_by_hand() {
    // prod: [.75 .5625 .375 .1875 0 0 0 .0625 .125 .1875 .25]; Σμ = 2.5, Σμx = 7.5.
    let fis = small(
        ["min", "max", "prod", "max", "centroid"],
        &["1 0, 1 (1) : 1", "2 0, 2 (1) : 1"],
    );
    let agg = fis.aggregated_output(&[2.5, 0.0], 0).expect("aggregates");
    assert_eq!(
        agg,
        [0.75, 0.5625, 0.375, 0.1875, 0.0, 0.0, 0.0, 0.0625, 0.125, 0.1875, 0.25]
    );
    assert!(close(eval1(&fis, &[2.5, 0.0]).0, 3.0, 1e-12));
}

#[test]
fn aggregation_by_hand() {
    // Both rules target L, strengths 0.75 and 0.25 (x1 = 2.5), implication min.
    let rules = ["1 0, 1 (1) : 1", "2 0, 1 (1) : 1"];
    let cases: [(&str, [f64; 5], f64); 3] = [
        ("max", [0.75, 0.75, 0.5, 0.25, 0.0], 2.5 / 2.25),
        ("sum", [1.0, 1.0, 0.75, 0.5, 0.0], 4.0 / 3.25),
        ("probor", [0.8125, 0.8125, 0.625, 0.4375, 0.0], 3.375 / 2.6875),
    ];
    for (agg_name, head, centroid) in cases {
        let fis = small(["min", "max", "min", agg_name, "centroid"], &rules);
        let agg = fis.aggregated_output(&[2.5, 0.0], 0).expect("aggregates");
        for (got, want) in agg.iter().zip(head) {
            assert!(close(*got, want, 1e-15), "{agg_name}: {agg:?}");
        }
        assert!(agg[4..].iter().all(|&v| v == 0.0));
        assert!(close(eval1(&fis, &[2.5, 0.0]).0, centroid, 1e-12), "{agg_name}");
    }
}

#[test]
fn and_or_not_and_weights_by_hand() {
    // x1 = 2.5 → low 0.75; x2 = 6 → high 0.6.
    let x = [2.5, 6.0];
    let strength = |methods: [&str; 5], rule: &str| {
        let fis = small(methods, &[rule]);
        let mut scratch = fis.scratch();
        fis.rule_firing(&x, &mut scratch).expect("fires")[0]
    };
    let c = |v: f64, w: f64| close(v, w, 1e-15);
    assert!(c(strength(STD, "1 2, 2 (1) : 1"), 0.6)); // AND min
    assert!(c(
        strength(["prod", "max", "min", "max", "centroid"], "1 2, 2 (1) : 1"),
        0.45
    ));
    assert!(c(strength(STD, "1 2, 2 (1) : 2"), 0.75)); // OR max
    assert!(c(
        strength(["min", "probor", "min", "max", "centroid"], "1 2, 2 (1) : 2"),
        0.9
    ));
    assert!(c(strength(STD, "-1 0, 1 (1) : 1"), 0.25)); // NOT low
    assert!(c(strength(STD, "1 -2, 1 (1) : 1"), 0.4)); // low AND NOT high
    assert!(c(strength(STD, "1 0, 1 (0.5) : 1"), 0.375)); // weight
    assert!(c(strength(STD, "0 2, 1 (1) : 2"), 0.6)); // OR with a don't care
}

#[test]
fn not_consequent_by_hand() {
    // w = 1 (x1 = 0): NOT L = [0 .25 .5 .75 1 1 1 1 1 1 1]; Σμ = 8.5, Σμx = 52.5.
    let (y, _) = eval1(&small(STD, &["1 0, -1 (1) : 1"]), &[0.0, 0.0]);
    assert!(close(y, 52.5 / 8.5, 1e-12), "{y}");
}

#[test]
fn no_rule_fired_gives_midpoint_and_flag() {
    // Only "high" rule, x1 = 0 → strength 0.
    let fis = small(STD, &["2 0, 2 (1) : 1"]);
    let (y, flags) = eval1(&fis, &[0.0, 0.0]);
    assert_eq!(y, 5.0);
    assert!(flags.no_rule_fired(0) && flags.any_no_rule_fired());
    assert_eq!(flags.no_rule_fired_mask(), 1);
    // A fired consequent that is zero on every sample (trimf[0.2 0.5 0.8]
    // between grid points) also leaves an empty set: midpoint + flag.
    for d in ["centroid", "bisector", "mom", "som", "lom"] {
        let (y, flags) = eval1(&small(with_defuzz(d), &["1 0, 3 (1) : 1"]), &[0.0, 0.0]);
        assert_eq!(y, 5.0, "{d}");
        assert!(flags.no_rule_fired(0), "{d}");
    }
    // Thesis gear shifter, far outside its input range.
    let (y, flags) = eval1(&thesis_gear_shifter(), &[400.0]);
    assert_eq!(y, 0.0);
    assert!(flags.no_rule_fired(0) && flags.input_out_of_range(0));
}

#[test]
fn inputs_outside_the_range_are_not_clipped() {
    // low = trimf[0 0 10] at x = -1 is 0 (MATLAB evaluates the raw value),
    // whereas clipping to 0 would give 1.
    let fis = small(STD, &["1 0, 1 (1) : 1", "2 0, 2 (1) : 1"]);
    let mut scratch = fis.scratch();
    let w = fis
        .rule_firing(&[-1.0, 0.0], &mut scratch)
        .expect("fires")
        .to_vec();
    assert_eq!(w, [0.0, 0.0]);
    let (y, flags) = eval1(&fis, &[11.0, 0.0]);
    assert!(flags.input_out_of_range(0) && !flags.input_out_of_range(1));
    assert_eq!(flags.input_out_of_range_mask(), 1);
    assert_eq!(y, 5.0, "high = trimf[0 10 10] at 11 is 0: nothing fires");
}

#[test]
fn bad_inputs_are_typed_errors() {
    let fis = thesis_force_controller();
    let mut scratch = fis.scratch();
    let mut out = [0.0];
    assert!(matches!(
        fis.evaluate(&[1.0]),
        Err(FuzzyError::InputCount { expected: 2, got: 1 })
    ));
    assert!(matches!(
        fis.evaluate(&[1.0, f64::NAN]),
        Err(FuzzyError::NonFiniteInput { index: 1, .. })
    ));
    assert!(matches!(
        fis.evaluate_into(&[f64::INFINITY, 0.0], &mut scratch, &mut out),
        Err(FuzzyError::NonFiniteInput { index: 0, .. })
    ));
    assert!(matches!(
        fis.evaluate_into(&[0.0, 0.0], &mut scratch, &mut [0.0, 0.0]),
        Err(FuzzyError::OutputCount { expected: 1, got: 2 })
    ));
    let synthetic = FuzzySystem::from_fis_str(SYNTHETIC_FIS).expect("parses");
    assert!(matches!(
        synthetic.evaluate_scalar(&[0.0, 0.5, 0.0], &mut synthetic.scratch()),
        Err(FuzzyError::OutputCount { expected: 2, got: 1 })
    ));
    let msg = fis.evaluate(&[f64::NAN, 0.0]).expect_err("NaN").to_string();
    assert!(msg.contains("RPMerr"), "{msg}");
}

#[test]
fn evaluation_does_not_allocate() {
    let systems = [
        thesis_force_controller(),
        thesis_gear_shifter(),
        FuzzySystem::from_fis_str(SYNTHETIC_FIS).expect("parses"),
    ];
    let inputs: [&[f64]; 3] = [&[3.7, -0.4], &[-8.0], &[1.0, 0.4, -2.0]];
    for (fis, x) in systems.iter().zip(inputs) {
        let mut scratch = fis.scratch();
        let mut out = vec![0.0; fis.num_outputs()];
        let before = allocations();
        for k in 0..100 {
            let shifted: [f64; 3] =
                std::array::from_fn(|i| x.get(i).copied().unwrap_or(0.0) + k as f64 * 0.01);
            fis.evaluate_into(&shifted[..x.len()], &mut scratch, &mut out)
                .expect("evaluates");
        }
        assert_eq!(allocations() - before, 0, "{}", fis.spec().name);
    }
    // The default (empty) scratch grows once, then no more allocations.
    let fis = thesis_gear_shifter();
    let mut scratch = Scratch::default();
    fis.evaluate_scalar(&[1.0], &mut scratch).expect("evaluates");
    let before = allocations();
    for k in 0..100 {
        fis.evaluate_scalar(&[k as f64 - 50.0], &mut scratch)
            .expect("evaluates");
    }
    assert_eq!(allocations() - before, 0);
}

#[test]
fn system_is_send_and_sync() {
    fn check<T: Send + Sync>() {}
    check::<FuzzySystem>();
    check::<Scratch>();
}

// ---------------------------------------------------------------------------
// .fis I/O
// ---------------------------------------------------------------------------

#[test]
fn fis_round_trip_covers_every_construct() {
    let spec = parse_fis(SYNTHETIC_FIS).expect("parses");
    // Every MF type, NOT antecedents and consequents, don't cares, zero
    // consequents, weights, OR rules, several outputs.
    let kinds: std::collections::HashSet<MfKind> = spec
        .inputs
        .iter()
        .chain(&spec.outputs)
        .flat_map(|v| v.mfs.iter().map(|m| m.mf.kind()))
        .collect();
    assert_eq!(kinds.len(), MfKind::ALL.len());
    assert!(spec.rules.iter().any(|r| r.antecedents.iter().any(|&i| i < 0)));
    assert!(spec.rules.iter().any(|r| r.consequents.iter().any(|&i| i < 0)));
    assert!(spec.rules.iter().any(|r| r.antecedents.contains(&0)));
    assert!(spec.rules.iter().any(|r| r.consequents.contains(&0)));
    assert!(spec.rules.iter().any(|r| r.weight != 1.0));
    assert!(spec.rules.iter().any(|r| r.connection == Connection::Or));
    assert_eq!(spec.outputs.len(), 2);

    for text in [SYNTHETIC_FIS, FORCE_CONTROLLER_FIS, GEAR_SHIFTER_FIS] {
        let spec = parse_fis(text).expect("parses");
        let written = write_fis(&spec);
        assert_eq!(written, text, "canonical text reproduced");
        assert_eq!(parse_fis(&written).expect("reparses"), spec);
        let sys = FuzzySystem::from_fis_str(text).expect("builds");
        assert_eq!(sys.to_string(), text);
        assert_eq!(text.parse::<FuzzySystem>().expect("FromStr"), sys);
    }

    // Every method name survives the round trip.
    let mut spec = parse_fis(SYNTHETIC_FIS).expect("parses");
    for &and in AndMethod::ALL {
        for &agg in AggMethod::ALL {
            for &d in DefuzzMethod::ALL {
                spec.and_method = and;
                spec.agg_method = agg;
                spec.defuzz_method = d;
                spec.or_method = OrMethod::Probor;
                spec.imp_method = ImpMethod::Prod;
                assert_eq!(parse_fis(&write_fis(&spec)).expect("reparses"), spec);
            }
        }
    }
}

#[test]
fn fis_reader_is_lenient_about_layout() {
    // CRLF, indentation, comments, extra blanks, no Version, commas in
    // parameter lists and MATLAB's double spaces in rules.
    let messy = GEAR_SHIFTER_FIS
        .replace("Version=2.0\n", "")
        .replace("[-300 -200 -20 -14]", "[-300, -200, -20, -14]")
        .replace("1, 5 (1) : 1", "1 ,  5  ( 1 )  :  1")
        .replace("[Output1]", "% a comment\n\n   [Output1]   ")
        .replace('\n', "\r\n");
    let spec = parse_fis(&messy).expect("lenient parse");
    assert_eq!(spec, parse_fis(GEAR_SHIFTER_FIS).expect("parses"));
    assert_eq!(spec.version, "2.0");
}

#[test]
fn malformed_files_report_line_and_expectation() {
    let base = FORCE_CONTROLLER_FIS;
    let check = |needle: &str, new: &str, want: fn(&FuzzyError) -> bool| {
        let (text, line) = replace_line(base, needle, new);
        let err = parse_fis(&text).expect_err(new);
        assert!(want(&err), "{new}: unexpected {err:?}");
        assert_eq!(err.line(), Some(line), "{new}: {err}");
        err.to_string()
    };
    let is_parse = |e: &FuzzyError| matches!(e, FuzzyError::Parse { .. });
    let is_invalid = |e: &FuzzyError| matches!(e, FuzzyError::Invalid { line: Some(_), .. });

    let msg = check(
        "MF1='veryFast'",
        "MF1='veryFast':'trapmf',[-150 -100 -10]",
        is_invalid,
    );
    assert!(msg.contains("Input1.MF1") && msg.contains("exactly 4"), "{msg}");
    let msg = check("Range=[-150 150]", "Range=[150 -150]", is_invalid);
    assert!(msg.contains("Input1.Range"), "{msg}");
    check("Range=[-10 10]", "Range=[-10]", is_parse);
    check("Type=", "Type='sugeno'", |e| {
        matches!(e, FuzzyError::UnsupportedType { .. })
    });
    let msg = check("3 2, 2 (1) : 1", "3 7, 2 (1) : 1", is_invalid);
    assert!(msg.contains("Rule 6") && msg.contains("-2..=2"), "{msg}");
    check("3 2, 2 (1) : 1", "3 2 2 (1) : 1", is_parse);
    check("3 2, 2 (1) : 1", "3, 2 (1) : 1", is_parse);
    check("3 2, 2 (1) : 1", "3 2, 2 (1.5) : 1", is_invalid);
    check("3 2, 2 (1) : 1", "3 2, 2 (1) : 3", is_invalid);
    check("3 2, 2 (1) : 1", "0 0, 2 (1) : 1", is_invalid);
    check("3 2, 2 (1) : 1", "3 2, 2 (x) : 1", is_parse);
    let msg = check("AndMethod", "AndMethod='mean'", is_invalid);
    assert!(msg.contains("min, prod"), "{msg}");
    check("DefuzzMethod", "DefuzzMethod='wtaver'", is_invalid);
    check("DefuzzMethod", "DefuzzMethod=centroid", is_parse);
    check("MF2='fast'", "MF2='fast':'trimf',[-9 -5.5 x]", is_parse);
    check("MF2='fast'", "MF2='fast':'trimf',[-2 -5.5 -9]", is_invalid);
    check("MF2='fast'", "MF2='fast':'foomf',[-9 -5.5 -2]", is_invalid);
    check("MF2='fast'", "MF2='fast' 'trimf' [-9 -5.5 -2]", is_parse);
    check("MF2='fast'", "MF7='fast':'trimf',[-9 -5.5 -2]", is_parse);
    check("NumInputs", "NumInputs=two", is_parse);
    check("NumInputs", "NumInputs=0", is_invalid);
    check("[Input2]", "[Input3]", is_parse);
    check("Name='RPMrate'", "Name RPMrate", is_parse);
    check("OrMethod", "Colour='red'", is_parse);

    // Errors found at the end of a section or file.
    let (text, _) = replace_line(base, "NumRules", "NumRules=8");
    let err = parse_fis(&text).expect_err("too few rules");
    assert_eq!(err.line(), Some(text.lines().count()), "{err}");
    let (text, _) = replace_line(base, "NumMFs=2", "NumMFs=3");
    let err = parse_fis(&text).expect_err("missing MF3");
    assert_eq!(err.line(), Some(line_of(base, "[Input2]")), "{err}");
    assert!(err.to_string().contains("MF3"), "{err}");
    let err = parse_fis(&format!("{base}[Extra]\n")).expect_err("trailing section");
    assert_eq!(err.line(), Some(base.lines().count() + 1));
    let err = parse_fis("").expect_err("empty");
    assert_eq!(err.line(), Some(1));
    let err = parse_fis("Name='x'\n").expect_err("no header");
    assert!(err.to_string().contains("[System]"), "{err}");
}

#[test]
fn sugeno_is_rejected_clearly() {
    let text = GEAR_SHIFTER_FIS.replace("Type='mamdani'", "Type='sugeno'");
    let err = parse_fis(&text).expect_err("sugeno");
    assert_eq!(
        err,
        FuzzyError::UnsupportedType {
            line: 3,
            found: "sugeno".into()
        }
    );
    assert!(err.to_string().contains("only 'mamdani'"));
}

#[test]
fn spec_validation_without_a_file() {
    let mut spec = parse_fis(GEAR_SHIFTER_FIS).expect("parses");
    spec.outputs[0].range = [1.0, 1.0];
    let err = FuzzySystem::new(spec.clone()).expect_err("bad range");
    assert!(
        matches!(&err, FuzzyError::Invalid { line: None, field, .. } if field == "Output1.Range"),
        "{err}"
    );
    spec.outputs[0].range = [-2.2, 2.2];
    spec.rules[0].weight = f64::NAN;
    assert!(FuzzySystem::new(spec.clone()).is_err());
    spec.rules[0].weight = 1.0;
    spec.name = "it's".into();
    assert!(FuzzySystem::new(spec.clone()).is_err());
    spec.name = "ok".into();
    assert!(FuzzySystem::with_points(spec.clone(), 1).is_err());
    assert!(FuzzySystem::with_points(spec.clone(), MAX_POINTS + 1).is_err());
    let sys = FuzzySystem::with_points(spec, 2).expect("two points are enough");
    assert_eq!(sys.output_grid(0), Some(&[-2.2, 2.2][..]));
}

// ---------------------------------------------------------------------------
// The thesis systems
// ---------------------------------------------------------------------------

#[test]
fn thesis_force_controller_points() {
    let fis = thesis_force_controller();
    let mut s = fis.scratch();
    let mut at = |e: f64, r: f64| fis.evaluate_scalar(&[e, r], &mut s).expect("evaluates").0;
    assert!(at(0.0, 0.0).abs() < 1e-12, "symmetric 'none'");
    assert!(close(at(50.0, 0.0), 0.7, 1e-9), "lotsMore centroid");
    assert!(close(at(-50.0, 0.0), -0.7, 1e-9), "wayLess centroid");
    assert!(close(at(-5.5, 0.0), -0.05 - 0.025 / 3.0, 0.01), "less");
    let up = at(0.0, 0.5);
    assert!(up < 0.0 && up > -0.05, "good ∧ pos → a little less: {up}");
    assert!(close(at(0.0, -0.5), -up, 1e-12), "mirror symmetry");
    assert!(
        close(at(0.0, 0.01), 0.0, 1e-12),
        "inside the ±0.02 rate dead band"
    );
    let (y, flags) = fis.evaluate_scalar(&[200.0, 0.0], &mut s).expect("evaluates");
    assert_eq!(y, 0.0);
    assert!(flags.no_rule_fired(0));
}

#[test]
fn thesis_gear_shifter_points() {
    let fis = thesis_gear_shifter();
    let mut s = fis.scratch();
    let mut at = |e: f64| fis.evaluate_scalar(&[e], &mut s).expect("evaluates").0;
    assert!(close(at(-30.0), 2.0, 0.05), "too fast → shift up 2");
    assert!(close(at(30.0), -2.0, 0.05), "too slow → shift down 2");
    assert!(close(at(-10.0), 1.0, 0.05));
    assert!(close(at(10.0), -1.0, 0.05));
    assert_eq!(at(0.0), 0.0);
    // normal dominates fast/slow strictly inside ±5 rpm (at ±5 they tie at 1/6).
    for e in [-4.5, -2.0, 2.0, 4.5] {
        assert_eq!(at(e).round(), 0.0, "dead zone at {e}");
    }
    // At exactly -300 the tooFast foot is 0: nothing fires, midpoint 0 (as MATLAB).
    assert!(fis.evaluate(&[-300.0]).expect("evaluates").flags.no_rule_fired(0));
    for (e, gears) in [(-250.0, 2.0), (-12.0, 1.0), (12.0, -1.0), (250.0, -2.0)] {
        assert_eq!(at(e).round(), gears, "cadenceErr {e}");
    }
}

// ---------------------------------------------------------------------------
// Agreement with the independent numpy reference
// ---------------------------------------------------------------------------

#[test]
fn matches_numpy_reference_cases() {
    let data: serde_json::Value = serde_json::from_str(CASES_JSON).expect("valid JSON");
    let tol = data["tolerance"].as_f64().expect("tolerance");
    let texts = data["systems"].as_object().expect("systems");
    let cases = data["cases"].as_array().expect("cases");
    assert!(cases.len() >= 300, "only {} cases", cases.len());
    let mut cache: HashMap<String, FuzzySystem> = HashMap::new();
    let mut worst = 0.0f64;
    let mut seen_methods = std::collections::HashSet::new();
    for (i, case) in cases.iter().enumerate() {
        let name = case["system"].as_str().expect("system");
        let n = case["n_points"].as_u64().expect("n_points") as usize;
        let methods = case.get("methods");
        let key = format!(
            "{name}/{n}/{}",
            methods.map(|m| m.to_string()).unwrap_or_default()
        );
        let fis = cache.entry(key).or_insert_with(|| {
            let mut spec = parse_fis(texts[name].as_str().expect("text")).expect("reference system parses");
            if let Some(m) = methods {
                let get = |k: &str| m[k].as_str().expect("method name");
                spec.and_method = AndMethod::from_name(get("AndMethod")).expect("and");
                spec.or_method = OrMethod::from_name(get("OrMethod")).expect("or");
                spec.imp_method = ImpMethod::from_name(get("ImpMethod")).expect("imp");
                spec.agg_method = AggMethod::from_name(get("AggMethod")).expect("agg");
                spec.defuzz_method = DefuzzMethod::from_name(get("DefuzzMethod")).expect("defuzz");
            }
            FuzzySystem::with_points(spec, n).expect("builds")
        });
        let s = fis.spec();
        seen_methods.insert((
            s.and_method,
            s.or_method,
            s.imp_method,
            s.agg_method,
            s.defuzz_method,
        ));
        let inputs: Vec<f64> = case["inputs"]
            .as_array()
            .expect("inputs")
            .iter()
            .map(|v| v.as_f64().expect("number"))
            .collect();
        let got = fis.evaluate(&inputs).expect("evaluates");
        let want = case["outputs"].as_array().expect("outputs");
        let flags = case["no_rule_fired"].as_array().expect("flags");
        for (o, w) in want.iter().enumerate() {
            let w = w.as_f64().expect("number");
            let diff = (got.outputs[o] - w).abs();
            worst = worst.max(diff);
            assert!(
                diff <= tol,
                "case {i} ({name}, n={n}, {:?}) output {o}: rust {} vs numpy {w}",
                methods,
                got.outputs[o]
            );
            assert_eq!(
                got.flags.no_rule_fired(o),
                flags[o].as_bool().expect("bool"),
                "case {i} flag {o}"
            );
        }
    }
    assert_eq!(
        seen_methods.len(),
        2 * 2 * 2 * 3 * 5,
        "every operator combination covered"
    );
    assert!(worst <= tol, "worst difference {worst}");
}

// ---------------------------------------------------------------------------
// Robustness: no panics, outputs inside the range
// ---------------------------------------------------------------------------

proptest! {
    #![proptest_config(ProptestConfig::with_cases(256))]

    #[test]
    fn outputs_stay_in_range(
        a in -1e6f64..1e6, b in -1e3f64..1e3, c in -1e6f64..1e6,
        combo in 0usize..120,
    ) {
        let mut spec = parse_fis(SYNTHETIC_FIS).expect("parses");
        spec.and_method = AndMethod::ALL[combo % 2];
        spec.or_method = OrMethod::ALL[(combo / 2) % 2];
        spec.imp_method = ImpMethod::ALL[(combo / 4) % 2];
        spec.agg_method = AggMethod::ALL[(combo / 8) % 3];
        spec.defuzz_method = DefuzzMethod::ALL[(combo / 24) % 5];
        let fis = FuzzySystem::new(spec).expect("builds");
        let e = fis.evaluate(&[a, b, c]).expect("finite inputs evaluate");
        for (o, y) in e.outputs.iter().enumerate() {
            let [lo, hi] = fis.spec().outputs[o].range;
            prop_assert!(y.is_finite() && *y >= lo && *y <= hi, "output {o} = {y}");
        }
    }

    #[test]
    fn parser_never_panics_on_mutations(pos in 0usize..1400, cut in 0usize..20, junk in "[ -~\n]{0,8}") {
        let text = SYNTHETIC_FIS;
        let pos = pos.min(text.len());
        let end = (pos + cut).min(text.len());
        if text.is_char_boundary(pos) && text.is_char_boundary(end) {
            let mutated = format!("{}{}{}", &text[..pos], junk, &text[end..]);
            if let Ok(spec) = parse_fis(&mutated) {
                // Whatever parses also round-trips and evaluates.
                prop_assert_eq!(parse_fis(&write_fis(&spec)).expect("reparses"), spec.clone());
                let fis = FuzzySystem::new(spec).expect("valid spec builds");
                let _ = fis.evaluate(&vec![0.5; fis.num_inputs()]);
            }
        }
    }
}
