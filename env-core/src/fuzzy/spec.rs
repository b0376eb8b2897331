//! The plain-data description of a Mamdani system (what a `.fis` file holds,
//! MATLAB's `fis` structure) and its validation.

use super::error::FuzzyError;
use super::membership::MembershipFunction;
use super::ops::{AggMethod, AndMethod, DefuzzMethod, ImpMethod, OrMethod};

/// Most inputs or outputs a system may have (the evaluation flags are bit masks).
pub const MAX_VARIABLES: usize = 64;

/// A named membership function (`MF1='name':'trimf',[a b c]`).
#[derive(Debug, Clone, PartialEq)]
pub struct NamedMf {
    /// The MF's label.
    pub name: String,
    /// The function and its parameters.
    pub mf: MembershipFunction,
}

/// An input or output variable (`[InputN]` / `[OutputN]` section).
#[derive(Debug, Clone, PartialEq)]
pub struct Variable {
    /// Variable name.
    pub name: String,
    /// `Range=[lo hi]`, `lo < hi`. Output sets are sampled on this range.
    pub range: [f64; 2],
    /// The membership functions, referenced by rules with 1-based indices.
    pub mfs: Vec<NamedMf>,
}

/// How a rule combines its antecedents (the `: 1` / `: 2` of a rule line).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Connection {
    /// Connection code 1: antecedents combined with the AND method.
    And,
    /// Connection code 2: antecedents combined with the OR method.
    Or,
}

impl Connection {
    /// The MATLAB connection code (1 = AND, 2 = OR).
    pub fn code(self) -> u8 {
        match self {
            Connection::And => 1,
            Connection::Or => 2,
        }
    }

    /// Parses a MATLAB connection code.
    pub fn from_code(code: i64) -> Option<Self> {
        match code {
            1 => Some(Connection::And),
            2 => Some(Connection::Or),
            _ => None,
        }
    }
}

/// One rule, in MATLAB's rule-list form (`1 0, 2 (1) : 1`).
///
/// Indices are 1-based MF numbers; 0 is "don't care" (antecedent) or "no
/// consequent for this output"; a negative index `-k` means NOT MF `k`
/// (degree `1 - μ`).
#[derive(Debug, Clone, PartialEq)]
pub struct Rule {
    /// One MF index per input.
    pub antecedents: Vec<i32>,
    /// One MF index per output.
    pub consequents: Vec<i32>,
    /// Rule weight in `[0, 1]`, multiplies the firing strength.
    pub weight: f64,
    /// AND or OR of the antecedents.
    pub connection: Connection,
}

/// A complete Mamdani system description (MATLAB's `fis` structure).
#[derive(Debug, Clone, PartialEq)]
pub struct FisSpec {
    /// System name (`Name=`).
    pub name: String,
    /// `Version=` as written in the file (MATLAB writes `2.0`).
    pub version: String,
    /// `AndMethod=`.
    pub and_method: AndMethod,
    /// `OrMethod=`.
    pub or_method: OrMethod,
    /// `ImpMethod=`.
    pub imp_method: ImpMethod,
    /// `AggMethod=`.
    pub agg_method: AggMethod,
    /// `DefuzzMethod=`.
    pub defuzz_method: DefuzzMethod,
    /// The input variables, in order.
    pub inputs: Vec<Variable>,
    /// The output variables, in order.
    pub outputs: Vec<Variable>,
    /// The rules, in order.
    pub rules: Vec<Rule>,
}

impl FisSpec {
    /// Checks everything MATLAB's `readfis`/`evalfis` check: names, ranges,
    /// MF parameters, rule shapes, MF indices, weights, and that every rule
    /// has at least one antecedent.
    pub fn validate(&self) -> Result<(), FuzzyError> {
        check_name("Name", &self.name)?;
        if self.version.trim().is_empty() || self.version.contains(['\n', '\r']) {
            return Err(FuzzyError::invalid(
                "Version",
                &self.version,
                "a non-empty single-line version string",
            ));
        }
        check_count("NumInputs", self.inputs.len(), 1)?;
        check_count("NumOutputs", self.outputs.len(), 1)?;
        for (i, var) in self.inputs.iter().enumerate() {
            check_variable(&format!("Input{}", i + 1), var)?;
        }
        for (i, var) in self.outputs.iter().enumerate() {
            check_variable(&format!("Output{}", i + 1), var)?;
        }
        for (r, rule) in self.rules.iter().enumerate() {
            check_rule(r + 1, rule, &self.inputs, &self.outputs)?;
        }
        Ok(())
    }
}

/// Number of inputs/outputs within `min..=MAX_VARIABLES`.
pub(crate) fn check_count(field: &str, n: usize, min: usize) -> Result<(), FuzzyError> {
    if n < min || n > MAX_VARIABLES {
        return Err(FuzzyError::invalid(field, n, format!("{min}..={MAX_VARIABLES}")));
    }
    Ok(())
}

/// Names are written between single quotes, so they may not contain one.
pub(crate) fn check_name(field: &str, name: &str) -> Result<(), FuzzyError> {
    if name.contains('\'') || name.chars().any(char::is_control) {
        return Err(FuzzyError::invalid(
            field,
            format!("'{name}'"),
            "text without single quotes or control characters",
        ));
    }
    Ok(())
}

/// A variable's name, range and MFs.
pub(crate) fn check_variable(label: &str, var: &Variable) -> Result<(), FuzzyError> {
    check_name(&format!("{label}.Name"), &var.name)?;
    check_range(&format!("{label}.Range"), var.range)?;
    for (k, named) in var.mfs.iter().enumerate() {
        let field = format!("{label}.MF{}", k + 1);
        check_name(&format!("{field} name"), &named.name)?;
        named.mf.check(&field)?;
    }
    Ok(())
}

/// `lo < hi`, both finite.
pub(crate) fn check_range(field: &str, [lo, hi]: [f64; 2]) -> Result<(), FuzzyError> {
    if !(lo.is_finite() && hi.is_finite() && lo < hi && (hi - lo).is_finite()) {
        return Err(FuzzyError::invalid(
            field,
            super::membership::format_params(&[lo, hi]),
            "[lo hi] with finite lo < hi",
        ));
    }
    Ok(())
}

/// A rule's shape, indices, weight and premise (1-based rule number `r`).
pub(crate) fn check_rule(
    r: usize,
    rule: &Rule,
    inputs: &[Variable],
    outputs: &[Variable],
) -> Result<(), FuzzyError> {
    if rule.antecedents.len() != inputs.len() {
        return Err(FuzzyError::invalid(
            format!("Rule {r} antecedent count"),
            rule.antecedents.len(),
            format!("exactly {} (NumInputs)", inputs.len()),
        ));
    }
    if rule.consequents.len() != outputs.len() {
        return Err(FuzzyError::invalid(
            format!("Rule {r} consequent count"),
            rule.consequents.len(),
            format!("exactly {} (NumOutputs)", outputs.len()),
        ));
    }
    let check_index = |kind: &str, j: usize, idx: i32, var: &Variable| {
        let n = var.mfs.len();
        if idx.unsigned_abs() as usize > n {
            return Err(FuzzyError::invalid(
                format!("Rule {r} {kind} {} ('{}') MF index", j + 1, var.name),
                idx,
                format!("-{n}..={n} (0 = none, negative = NOT)"),
            ));
        }
        Ok(())
    };
    for (j, (&idx, var)) in rule.antecedents.iter().zip(inputs).enumerate() {
        check_index("input", j, idx, var)?;
    }
    for (j, (&idx, var)) in rule.consequents.iter().zip(outputs).enumerate() {
        check_index("output", j, idx, var)?;
    }
    if rule.antecedents.iter().all(|&i| i == 0) {
        return Err(FuzzyError::invalid(
            format!("Rule {r} antecedents"),
            "all 0 (no premise)",
            "at least one nonzero MF index",
        ));
    }
    if !(0.0..=1.0).contains(&rule.weight) {
        return Err(FuzzyError::invalid(
            format!("Rule {r} weight"),
            rule.weight,
            "0..=1",
        ));
    }
    Ok(())
}
