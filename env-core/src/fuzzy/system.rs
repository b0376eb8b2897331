//! The compiled Mamdani system and its allocation-free evaluation
//! (MATLAB `evalfis` with `NumSamplePoints` output samples).

use super::defuzz::defuzzify;
use super::error::FuzzyError;
use super::spec::{Connection, FisSpec};

/// MATLAB's default number of output samples (`evalfis` `NumSamplePoints`).
pub const DEFAULT_POINTS: usize = 101;

/// Largest accepted number of output samples.
pub const MAX_POINTS: usize = 1_000_000;

/// A validated Mamdani fuzzy inference system, ready to evaluate.
///
/// Built from a [`FisSpec`]; the output grids and every output MF sampled on
/// them are computed once here, so evaluation allocates nothing. Immutable,
/// `Send + Sync`: share it between threads and give each thread its own
/// [`Scratch`].
#[derive(Debug, Clone)]
pub struct FuzzySystem {
    spec: FisSpec,
    n_points: usize,
    /// Offset of each input's first MF in `Scratch::mu`.
    mf_offset: Vec<usize>,
    n_input_mfs: usize,
    rules: Vec<CompiledRule>,
    outputs: Vec<CompiledOutput>,
}

impl PartialEq for FuzzySystem {
    fn eq(&self, other: &Self) -> bool {
        self.spec == other.spec && self.n_points == other.n_points
    }
}

#[derive(Debug, Clone)]
struct Term {
    slot: usize,
    negate: bool,
}

#[derive(Debug, Clone)]
struct CompiledRule {
    terms: Vec<Term>,
    connection: Connection,
    weight: f64,
}

/// An output MF (or its NOT) sampled on the output grid, with the index range
/// outside which it is zero.
#[derive(Debug, Clone)]
struct Curve {
    values: Vec<f64>,
    /// `start..end` holds every nonzero sample (empty when all are zero).
    start: usize,
    end: usize,
}

#[derive(Debug, Clone)]
struct CompiledOutput {
    grid: Vec<f64>,
    midpoint: f64,
    curves: Vec<Curve>,
    /// `(rule index, curve index)` for each rule with a consequent here.
    links: Vec<(usize, usize)>,
}

/// Reusable working memory for [`FuzzySystem::evaluate_into`].
///
/// Create it once with [`FuzzySystem::scratch`] (or `Scratch::default()`,
/// which grows on first use) and reuse it for every call.
#[derive(Debug, Clone, Default)]
pub struct Scratch {
    mu: Vec<f64>,
    strength: Vec<f64>,
    agg: Vec<f64>,
}

/// Conditions met during one evaluation (bit `k` refers to output/input `k`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Hash)]
pub struct EvalFlags {
    no_rule_fired: u64,
    out_of_range: u64,
}

impl EvalFlags {
    /// True if output `k`'s aggregated set was zero everywhere (no rule
    /// fired, or the fired consequents are zero on every sample), so the
    /// output is the midpoint of its range, as MATLAB does.
    pub fn no_rule_fired(&self, output: usize) -> bool {
        output < 64 && self.no_rule_fired & (1 << output) != 0
    }

    /// True if [`Self::no_rule_fired`] holds for any output.
    pub fn any_no_rule_fired(&self) -> bool {
        self.no_rule_fired != 0
    }

    /// Bit mask of the outputs for which no rule fired.
    pub fn no_rule_fired_mask(&self) -> u64 {
        self.no_rule_fired
    }

    /// True if input `k` lay outside its declared range (it is still used
    /// unclipped, as MATLAB does; MATLAB only warns).
    pub fn input_out_of_range(&self, input: usize) -> bool {
        input < 64 && self.out_of_range & (1 << input) != 0
    }

    /// True if any input lay outside its range.
    pub fn any_input_out_of_range(&self) -> bool {
        self.out_of_range != 0
    }

    /// Bit mask of the inputs that lay outside their ranges.
    pub fn input_out_of_range_mask(&self) -> u64 {
        self.out_of_range
    }
}

/// The result of [`FuzzySystem::evaluate`].
#[derive(Debug, Clone, PartialEq)]
pub struct Evaluation {
    /// One crisp value per output.
    pub outputs: Vec<f64>,
    /// What happened during evaluation.
    pub flags: EvalFlags,
}

impl FuzzySystem {
    /// Validates `spec` and compiles it with MATLAB's default 101 output samples.
    pub fn new(spec: FisSpec) -> Result<Self, FuzzyError> {
        Self::with_points(spec, DEFAULT_POINTS)
    }

    /// Validates `spec` and compiles it with `n_points` output samples,
    /// `2..=MAX_POINTS` (MATLAB `evalfis(..., 'NumSamplePoints', n)`).
    pub fn with_points(spec: FisSpec, n_points: usize) -> Result<Self, FuzzyError> {
        spec.validate()?;
        if !(2..=MAX_POINTS).contains(&n_points) {
            return Err(FuzzyError::invalid(
                "number of output samples",
                n_points,
                format!("2..={MAX_POINTS}"),
            ));
        }
        let mut mf_offset = Vec::with_capacity(spec.inputs.len());
        let mut n_input_mfs = 0;
        for var in &spec.inputs {
            mf_offset.push(n_input_mfs);
            n_input_mfs += var.mfs.len();
        }
        let rules = spec
            .rules
            .iter()
            .map(|rule| CompiledRule {
                terms: rule
                    .antecedents
                    .iter()
                    .enumerate()
                    .filter(|(_, &idx)| idx != 0)
                    .map(|(j, &idx)| Term {
                        slot: mf_offset[j] + idx.unsigned_abs() as usize - 1,
                        negate: idx < 0,
                    })
                    .collect(),
                connection: rule.connection,
                weight: rule.weight,
            })
            .collect();
        let outputs = (0..spec.outputs.len())
            .map(|o| compile_output(&spec, o, n_points))
            .collect();
        Ok(FuzzySystem {
            spec,
            n_points,
            mf_offset,
            n_input_mfs,
            rules,
            outputs,
        })
    }

    /// The system description.
    pub fn spec(&self) -> &FisSpec {
        &self.spec
    }

    /// Consumes the system, returning its description.
    pub fn into_spec(self) -> FisSpec {
        self.spec
    }

    /// Number of output samples used for defuzzification.
    pub fn n_points(&self) -> usize {
        self.n_points
    }

    /// Number of inputs.
    pub fn num_inputs(&self) -> usize {
        self.spec.inputs.len()
    }

    /// Number of outputs.
    pub fn num_outputs(&self) -> usize {
        self.spec.outputs.len()
    }

    /// The sample points of output `k` (`lo + i·(hi−lo)/(n−1)`, the last one
    /// exactly `hi`, like `linspace`), or `None` if there is no such output.
    pub fn output_grid(&self, output: usize) -> Option<&[f64]> {
        self.outputs.get(output).map(|o| o.grid.as_slice())
    }

    /// Working memory sized for this system.
    pub fn scratch(&self) -> Scratch {
        Scratch {
            mu: vec![0.0; self.n_input_mfs],
            strength: vec![0.0; self.rules.len()],
            agg: vec![0.0; self.n_points],
        }
    }

    /// Evaluates the system (MATLAB `evalfis(fis, inputs)`), allocating the result.
    pub fn evaluate(&self, inputs: &[f64]) -> Result<Evaluation, FuzzyError> {
        let mut scratch = self.scratch();
        let mut outputs = vec![0.0; self.num_outputs()];
        let flags = self.evaluate_into(inputs, &mut scratch, &mut outputs)?;
        Ok(Evaluation { outputs, flags })
    }

    /// Evaluates a single-output system, returning its crisp value; no
    /// allocation once `scratch` is sized. Fails with
    /// [`FuzzyError::OutputCount`] if the system has several outputs.
    pub fn evaluate_scalar(
        &self,
        inputs: &[f64],
        scratch: &mut Scratch,
    ) -> Result<(f64, EvalFlags), FuzzyError> {
        let mut out = 0.0;
        let flags = self.evaluate_into(inputs, scratch, std::slice::from_mut(&mut out))?;
        Ok((out, flags))
    }

    /// Evaluates the system into `outputs` (one slot per output) without
    /// allocating (a too-small `scratch` is grown once).
    ///
    /// Follows MATLAB's discrete Mamdani evaluation: input MF degrees at the
    /// raw (unclipped) inputs; each rule's AND/OR over its antecedents
    /// (don't-cares skipped, NOT = `1 − μ`) times its weight; implication of
    /// that strength on the consequent sampled on the output grid;
    /// aggregation over rules in rule order; defuzzification. If the summed
    /// firing strength is zero, or an output's aggregated set is zero
    /// everywhere, that output is the midpoint of its range and flagged.
    pub fn evaluate_into(
        &self,
        inputs: &[f64],
        scratch: &mut Scratch,
        outputs: &mut [f64],
    ) -> Result<EvalFlags, FuzzyError> {
        let spec = &self.spec;
        if inputs.len() != spec.inputs.len() {
            return Err(FuzzyError::InputCount {
                expected: spec.inputs.len(),
                got: inputs.len(),
            });
        }
        if outputs.len() != spec.outputs.len() {
            return Err(FuzzyError::OutputCount {
                expected: spec.outputs.len(),
                got: outputs.len(),
            });
        }
        let (mut flags, total) = self.fire(inputs, scratch)?;
        let Scratch { strength, agg, .. } = scratch;
        for (o, (out, compiled)) in outputs.iter_mut().zip(&self.outputs).enumerate() {
            let value = if total == 0.0 {
                None
            } else {
                self.aggregate_and_defuzz(compiled, strength, agg)
            };
            *out = match value {
                Some(v) => v,
                None => {
                    flags.no_rule_fired |= 1 << o;
                    compiled.midpoint
                }
            };
            if !out.is_finite() {
                return Err(FuzzyError::NonFiniteOutput {
                    index: o,
                    name: spec.outputs[o].name.clone(),
                    value: *out,
                });
            }
        }
        Ok(flags)
    }

    /// Rule firing strengths, weights applied (MATLAB `evalfis`'s
    /// `ruleFiring` output), computed into `scratch` and borrowed from it.
    pub fn rule_firing<'s>(&self, inputs: &[f64], scratch: &'s mut Scratch) -> Result<&'s [f64], FuzzyError> {
        self.fire(inputs, scratch)?;
        Ok(&scratch.strength[..self.rules.len()])
    }

    /// The aggregated output fuzzy set of output `output` sampled on
    /// [`Self::output_grid`] (MATLAB `evalfis`'s `aggregatedOut`), allocating.
    pub fn aggregated_output(&self, inputs: &[f64], output: usize) -> Result<Vec<f64>, FuzzyError> {
        let compiled = self.outputs.get(output).ok_or_else(|| {
            FuzzyError::invalid("output index", output, format!("0..{}", self.outputs.len()))
        })?;
        let mut scratch = self.scratch();
        self.fire(inputs, &mut scratch)?;
        // `aggregate` writes only the active part; the rest stays zero.
        let mut agg = vec![0.0; self.n_points];
        self.aggregate(compiled, &scratch.strength, &mut agg);
        Ok(agg)
    }

    /// Checks the inputs, computes input MF degrees and weighted firing
    /// strengths into `scratch`; returns the flags so far and the summed
    /// strength.
    fn fire(&self, inputs: &[f64], scratch: &mut Scratch) -> Result<(EvalFlags, f64), FuzzyError> {
        let spec = &self.spec;
        if inputs.len() != spec.inputs.len() {
            return Err(FuzzyError::InputCount {
                expected: spec.inputs.len(),
                got: inputs.len(),
            });
        }
        let mut flags = EvalFlags::default();
        for (j, (&x, var)) in inputs.iter().zip(&spec.inputs).enumerate() {
            if !x.is_finite() {
                return Err(FuzzyError::NonFiniteInput {
                    index: j,
                    name: var.name.clone(),
                    value: x,
                });
            }
            if x < var.range[0] || x > var.range[1] {
                flags.out_of_range |= 1 << j;
            }
        }
        self.fit(scratch);
        let Scratch { mu, strength, .. } = scratch;
        for ((&x, var), &off) in inputs.iter().zip(&spec.inputs).zip(&self.mf_offset) {
            for (slot, named) in mu[off..off + var.mfs.len()].iter_mut().zip(&var.mfs) {
                *slot = named.mf.eval(x);
            }
        }
        let mut total = 0.0;
        for (s, rule) in strength.iter_mut().zip(&self.rules) {
            *s = rule.weight * self.premise(rule, mu);
            total += *s;
        }
        Ok((flags, total))
    }

    fn fit(&self, scratch: &mut Scratch) {
        if scratch.mu.len() < self.n_input_mfs {
            scratch.mu.resize(self.n_input_mfs, 0.0);
        }
        if scratch.strength.len() < self.rules.len() {
            scratch.strength.resize(self.rules.len(), 0.0);
        }
        if scratch.agg.len() < self.n_points {
            scratch.agg.resize(self.n_points, 0.0);
        }
    }

    /// The rule's combined antecedent degree (before the weight).
    #[inline]
    fn premise(&self, rule: &CompiledRule, mu: &[f64]) -> f64 {
        let degree = |t: &Term| {
            let m = mu[t.slot];
            if t.negate {
                1.0 - m
            } else {
                m
            }
        };
        match rule.connection {
            Connection::And => {
                let and = self.spec.and_method;
                rule.terms.iter().fold(1.0, |acc, t| and.apply(acc, degree(t)))
            }
            Connection::Or => {
                let or = self.spec.or_method;
                rule.terms.iter().fold(0.0, |acc, t| or.apply(acc, degree(t)))
            }
        }
    }

    /// Implication + aggregation, then defuzzification; `None` if the
    /// aggregated set is zero everywhere.
    fn aggregate_and_defuzz(&self, out: &CompiledOutput, strength: &[f64], agg: &mut [f64]) -> Option<f64> {
        let (lo, hi) = self.aggregate(out, strength, agg)?;
        defuzzify(self.spec.defuzz_method, &out.grid[lo..hi], &agg[lo..hi])
    }

    /// Implication + aggregation into `agg[lo..hi]`, the part of the grid
    /// where some fired consequent is nonzero (zero elsewhere); `None` if
    /// there is no such part.
    ///
    /// Rules with zero strength and samples where a consequent is zero add
    /// exactly nothing under max, sum and probor, so they are skipped.
    fn aggregate(&self, out: &CompiledOutput, strength: &[f64], agg: &mut [f64]) -> Option<(usize, usize)> {
        let (mut lo, mut hi) = (usize::MAX, 0);
        for &(r, c) in &out.links {
            let curve = &out.curves[c];
            if strength[r] != 0.0 && curve.start < curve.end {
                lo = lo.min(curve.start);
                hi = hi.max(curve.end);
            }
        }
        if lo >= hi {
            return None;
        }
        let active = &mut agg[lo..hi];
        active.fill(0.0);
        let (imp, aggm) = (self.spec.imp_method, self.spec.agg_method);
        for &(r, c) in &out.links {
            let w = strength[r];
            let curve = &out.curves[c];
            if w == 0.0 || curve.start >= curve.end {
                continue;
            }
            let dst = &mut active[curve.start - lo..curve.end - lo];
            for (a, &m) in dst.iter_mut().zip(&curve.values[curve.start..curve.end]) {
                *a = aggm.apply(*a, imp.apply(w, m));
            }
        }
        Some((lo, hi))
    }
}

/// Samples output `o`'s MFs (and the NOTs the rules use) on its grid.
fn compile_output(spec: &FisSpec, o: usize, n: usize) -> CompiledOutput {
    let var = &spec.outputs[o];
    let [lo, hi] = var.range;
    let step = (hi - lo) / (n - 1) as f64;
    let mut grid: Vec<f64> = (0..n).map(|i| lo + i as f64 * step).collect();
    grid[n - 1] = hi;
    let mut curves: Vec<Curve> = Vec::new();
    // (signed MF index, curve index) already built.
    let mut built: Vec<(i32, usize)> = Vec::new();
    let mut links = Vec::new();
    for (r, rule) in spec.rules.iter().enumerate() {
        let idx = rule.consequents[o];
        if idx == 0 {
            continue;
        }
        let c = match built.iter().find(|(k, _)| *k == idx) {
            Some(&(_, c)) => c,
            None => {
                let mf = &var.mfs[idx.unsigned_abs() as usize - 1].mf;
                let values: Vec<f64> = grid
                    .iter()
                    .map(|&x| {
                        let m = mf.eval(x);
                        if idx < 0 {
                            1.0 - m
                        } else {
                            m
                        }
                    })
                    .collect();
                let start = values.iter().position(|&v| v != 0.0).unwrap_or(0);
                let end = values.iter().rposition(|&v| v != 0.0).map_or(0, |e| e + 1);
                curves.push(Curve { values, start, end });
                built.push((idx, curves.len() - 1));
                curves.len() - 1
            }
        };
        links.push((r, c));
    }
    CompiledOutput {
        grid,
        midpoint: (lo + hi) / 2.0,
        curves,
        links,
    }
}
