//! Reading and writing MATLAB `.fis` text (`readfis` / `writefis`).
//!
//! The layout is MATLAB's: a `[System]` section, `[Input1]..[InputN]`,
//! `[Output1]..[OutputM]` and `[Rules]`, in that order, with `Key=Value`
//! lines. Blank lines and lines starting with `%` are ignored. A missing
//! `Version=` defaults to `2.0`. [`write_fis`] produces the canonical form,
//! which [`parse_fis`] reads back to an equal [`FisSpec`].

use super::error::FuzzyError;
use super::membership::{format_params, MembershipFunction, MfKind};
use super::ops::{AggMethod, AndMethod, DefuzzMethod, ImpMethod, OrMethod};
use super::spec::{self, Connection, FisSpec, NamedMf, Rule, Variable};
use std::fmt::Write as _;

/// Formats a number as the shortest text that parses back to the same
/// `f64` (integers without a decimal point, like MATLAB's `num2str`).
pub fn format_number(v: f64) -> String {
    if v == 0.0 {
        return "0".to_string();
    }
    let plain = format!("{v}");
    if plain.len() <= 16 {
        plain
    } else {
        format!("{v:e}")
    }
}

/// Writes `spec` as canonical MATLAB `.fis` text (MATLAB `writefis`).
pub fn write_fis(spec: &FisSpec) -> String {
    let mut s = String::new();
    // Writing into a String cannot fail.
    let _ = write!(
        s,
        "[System]\nName='{}'\nType='mamdani'\nVersion={}\nNumInputs={}\nNumOutputs={}\nNumRules={}\n\
         AndMethod='{}'\nOrMethod='{}'\nImpMethod='{}'\nAggMethod='{}'\nDefuzzMethod='{}'\n",
        spec.name,
        spec.version,
        spec.inputs.len(),
        spec.outputs.len(),
        spec.rules.len(),
        spec.and_method.name(),
        spec.or_method.name(),
        spec.imp_method.name(),
        spec.agg_method.name(),
        spec.defuzz_method.name(),
    );
    let sections = spec
        .inputs
        .iter()
        .enumerate()
        .map(|(i, v)| ("Input", i, v))
        .chain(spec.outputs.iter().enumerate().map(|(i, v)| ("Output", i, v)));
    for (kind, i, var) in sections {
        let _ = write!(
            s,
            "\n[{kind}{}]\nName='{}'\nRange={}\nNumMFs={}\n",
            i + 1,
            var.name,
            format_params(&var.range),
            var.mfs.len()
        );
        for (k, named) in var.mfs.iter().enumerate() {
            let _ = writeln!(
                s,
                "MF{}='{}':'{}',{}",
                k + 1,
                named.name,
                named.mf.kind().name(),
                format_params(named.mf.params())
            );
        }
    }
    s.push_str("\n[Rules]\n");
    for rule in &spec.rules {
        let join = |v: &[i32]| v.iter().map(i32::to_string).collect::<Vec<_>>().join(" ");
        let _ = writeln!(
            s,
            "{}, {} ({}) : {}",
            join(&rule.antecedents),
            join(&rule.consequents),
            format_number(rule.weight),
            rule.connection.code()
        );
    }
    s
}

/// Parses MATLAB `.fis` text into a validated [`FisSpec`] (MATLAB `readfis`).
///
/// Errors carry the 1-based line number: [`FuzzyError::Parse`] for syntax,
/// [`FuzzyError::UnsupportedType`] for non-Mamdani systems and
/// [`FuzzyError::Invalid`] (with `line`) for out-of-range values.
pub fn parse_fis(text: &str) -> Result<FisSpec, FuzzyError> {
    let lines: Vec<(usize, &str)> = text
        .lines()
        .enumerate()
        .map(|(i, l)| (i + 1, l.trim()))
        .filter(|(_, l)| !l.is_empty() && !l.starts_with('%'))
        .collect();
    let eof_line = text.lines().count().max(1);
    let mut p = Parser {
        lines,
        pos: 0,
        eof_line,
    };
    let sys = p.system()?;
    let mut inputs = Vec::with_capacity(sys.num_inputs);
    for i in 0..sys.num_inputs {
        inputs.push(p.variable("Input", i + 1)?);
    }
    let mut outputs = Vec::with_capacity(sys.num_outputs);
    for i in 0..sys.num_outputs {
        outputs.push(p.variable("Output", i + 1)?);
    }
    let rules = p.rules(sys.num_rules, &inputs, &outputs)?;
    if let Some(&(line, text)) = p.lines.get(p.pos) {
        return Err(FuzzyError::parse(line, "end of file after the rules", text));
    }
    let spec = FisSpec {
        name: sys.name,
        version: sys.version,
        and_method: sys.and_method,
        or_method: sys.or_method,
        imp_method: sys.imp_method,
        agg_method: sys.agg_method,
        defuzz_method: sys.defuzz_method,
        inputs,
        outputs,
        rules,
    };
    spec.validate()?;
    Ok(spec)
}

struct SystemHeader {
    name: String,
    version: String,
    num_inputs: usize,
    num_outputs: usize,
    num_rules: usize,
    and_method: AndMethod,
    or_method: OrMethod,
    imp_method: ImpMethod,
    agg_method: AggMethod,
    defuzz_method: DefuzzMethod,
}

struct Parser<'a> {
    lines: Vec<(usize, &'a str)>,
    pos: usize,
    eof_line: usize,
}

/// The `Key=Value` lines of one section.
struct Section<'a> {
    header_line: usize,
    name: String,
    pairs: Vec<(usize, &'a str, &'a str)>,
}

impl<'a> Section<'a> {
    /// Removes and returns the value of `key` (error if missing).
    fn take(&mut self, key: &str) -> Result<(usize, &'a str), FuzzyError> {
        self.take_opt(key)?.ok_or_else(|| {
            FuzzyError::parse(
                self.header_line,
                format!("a `{key}=` line in section [{}]", self.name),
                format!("[{}] without {key}", self.name),
            )
        })
    }

    fn take_opt(&mut self, key: &str) -> Result<Option<(usize, &'a str)>, FuzzyError> {
        let mut found = None;
        let mut i = 0;
        while i < self.pairs.len() {
            if self.pairs[i].1 == key {
                let (line, _, value) = self.pairs.remove(i);
                if found.is_some() {
                    return Err(FuzzyError::parse(
                        line,
                        format!("a single `{key}=` line"),
                        format!("{key}={value}"),
                    ));
                }
                found = Some((line, value));
            } else {
                i += 1;
            }
        }
        Ok(found)
    }

    /// Fails on the first key that is neither in `known` nor (if `mf_keys`)
    /// an `MF…` key.
    fn reject_unknown(&self, known: &[&str], mf_keys: bool) -> Result<(), FuzzyError> {
        for &(line, key, _) in &self.pairs {
            if !(known.contains(&key) || (mf_keys && key.starts_with("MF"))) {
                let mut allowed = known.join(", ");
                if mf_keys {
                    allowed.push_str(", MF1, MF2, ...");
                }
                return Err(FuzzyError::parse(
                    line,
                    format!("a [{}] key ({allowed})", self.name),
                    key,
                ));
            }
        }
        Ok(())
    }

    /// Fails on the first key nobody asked for.
    fn finish(&self, allowed: &str) -> Result<(), FuzzyError> {
        match self.pairs.first() {
            Some(&(line, key, _)) => Err(FuzzyError::parse(line, allowed.to_string(), key)),
            None => Ok(()),
        }
    }
}

impl<'a> Parser<'a> {
    fn found_here(&self) -> (usize, String) {
        match self.lines.get(self.pos) {
            Some(&(line, text)) => (line, text.to_string()),
            None => (self.eof_line, "end of file".to_string()),
        }
    }

    /// Reads `[name]` and the `Key=Value` lines up to the next header.
    fn section(&mut self, name: &str) -> Result<Section<'a>, FuzzyError> {
        let (line, found) = self.found_here();
        if found != format!("[{name}]") {
            return Err(FuzzyError::parse(line, format!("section header [{name}]"), found));
        }
        self.pos += 1;
        let mut pairs = Vec::new();
        while let Some(&(l, text)) = self.lines.get(self.pos) {
            if text.starts_with('[') {
                break;
            }
            let (key, value) = text
                .split_once('=')
                .ok_or_else(|| FuzzyError::parse(l, "a `Key=Value` line", text))?;
            pairs.push((l, key.trim(), value.trim()));
            self.pos += 1;
        }
        Ok(Section {
            header_line: line,
            name: name.to_string(),
            pairs,
        })
    }

    fn system(&mut self) -> Result<SystemHeader, FuzzyError> {
        let mut sec = self.section("System")?;
        sec.reject_unknown(
            &[
                "Name",
                "Type",
                "Version",
                "NumInputs",
                "NumOutputs",
                "NumRules",
                "AndMethod",
                "OrMethod",
                "ImpMethod",
                "AggMethod",
                "DefuzzMethod",
            ],
            false,
        )?;
        let (line, ty) = sec.take("Type")?;
        let ty = quoted(line, "Type", ty)?;
        if ty != "mamdani" {
            return Err(FuzzyError::UnsupportedType {
                line,
                found: ty.to_string(),
            });
        }
        let (line, name) = sec.take("Name")?;
        let name = quoted(line, "Name", name)?.to_string();
        let version = match sec.take_opt("Version")? {
            Some((_, v)) => v.to_string(),
            None => "2.0".to_string(),
        };
        let num_inputs = count(sec.take("NumInputs")?, "NumInputs", 1)?;
        let num_outputs = count(sec.take("NumOutputs")?, "NumOutputs", 1)?;
        let (line, v) = sec.take("NumRules")?;
        let num_rules = integer(line, "NumRules", v)?;
        let header = SystemHeader {
            name,
            version,
            num_inputs,
            num_outputs,
            num_rules,
            and_method: method(
                sec.take("AndMethod")?,
                "AndMethod",
                AndMethod::from_name,
                AndMethod::allowed,
            )?,
            or_method: method(
                sec.take("OrMethod")?,
                "OrMethod",
                OrMethod::from_name,
                OrMethod::allowed,
            )?,
            imp_method: method(
                sec.take("ImpMethod")?,
                "ImpMethod",
                ImpMethod::from_name,
                ImpMethod::allowed,
            )?,
            agg_method: method(
                sec.take("AggMethod")?,
                "AggMethod",
                AggMethod::from_name,
                AggMethod::allowed,
            )?,
            defuzz_method: method(
                sec.take("DefuzzMethod")?,
                "DefuzzMethod",
                DefuzzMethod::from_name,
                DefuzzMethod::allowed,
            )?,
        };
        sec.finish("a [System] key (Name, Type, Version, NumInputs, NumOutputs, NumRules, AndMethod, OrMethod, ImpMethod, AggMethod, DefuzzMethod)")?;
        Ok(header)
    }

    fn variable(&mut self, kind: &str, index: usize) -> Result<Variable, FuzzyError> {
        let label = format!("{kind}{index}");
        let mut sec = self.section(&label)?;
        sec.reject_unknown(&["Name", "Range", "NumMFs"], true)?;
        let (line, name) = sec.take("Name")?;
        let name = quoted(line, "Name", name)?.to_string();
        spec::check_name(&format!("{label}.Name"), &name).map_err(|e| e.at_line(line))?;
        let (line, raw) = sec.take("Range")?;
        let range: [f64; 2] = numbers(line, "Range", raw)?
            .try_into()
            .map_err(|_| FuzzyError::parse(line, "Range=[lo hi] with two numbers", format!("Range={raw}")))?;
        spec::check_range(&format!("{label}.Range"), range).map_err(|e| e.at_line(line))?;
        let (nline, n) = sec.take("NumMFs")?;
        let num_mfs = integer(nline, "NumMFs", n)?;
        let mut mfs = Vec::with_capacity(num_mfs.min(1024));
        let (mf_pairs, rest): (Vec<_>, Vec<_>) =
            sec.pairs.drain(..).partition(|(_, key, _)| key.starts_with("MF"));
        sec.pairs = rest;
        for (line, key, value) in mf_pairs {
            let want = format!("MF{}", mfs.len() + 1);
            if mfs.len() == num_mfs {
                return Err(FuzzyError::parse(
                    line,
                    format!("no more MF lines (NumMFs={num_mfs})"),
                    key,
                ));
            }
            if key != want {
                return Err(FuzzyError::parse(
                    line,
                    format!("`{want}=` (MF lines numbered in order)"),
                    key,
                ));
            }
            mfs.push(mf_line(line, &format!("{label}.{key}"), value)?);
        }
        if mfs.len() < num_mfs {
            return Err(FuzzyError::parse(
                sec.header_line,
                format!(
                    "a `MF{}=` line in section [{label}] (NumMFs={num_mfs})",
                    mfs.len() + 1
                ),
                format!("[{label}] with {} MF line(s)", mfs.len()),
            ));
        }
        sec.finish(&format!("Name, Range, NumMFs or MF1..MF{num_mfs} in [{label}]"))?;
        Ok(Variable { name, range, mfs })
    }

    fn rules(
        &mut self,
        num_rules: usize,
        inputs: &[Variable],
        outputs: &[Variable],
    ) -> Result<Vec<Rule>, FuzzyError> {
        let (header_line, found) = self.found_here();
        if found != "[Rules]" {
            return Err(FuzzyError::parse(header_line, "section header [Rules]", found));
        }
        self.pos += 1;
        let mut rules = Vec::with_capacity(num_rules.min(4096));
        while let Some(&(line, text)) = self.lines.get(self.pos) {
            if text.starts_with('[') {
                break;
            }
            let rule = rule_line(line, text, inputs.len(), outputs.len())?;
            spec::check_rule(rules.len() + 1, &rule, inputs, outputs).map_err(|e| e.at_line(line))?;
            rules.push(rule);
            self.pos += 1;
        }
        if rules.len() != num_rules {
            let (line, found) = self.found_here();
            return Err(FuzzyError::parse(
                line,
                format!("{num_rules} rule line(s) (NumRules={num_rules})"),
                format!("{} rule line(s), then {found}", rules.len()),
            ));
        }
        Ok(rules)
    }
}

/// `'text'` → `text`.
fn quoted<'a>(line: usize, key: &str, value: &'a str) -> Result<&'a str, FuzzyError> {
    value
        .strip_prefix('\'')
        .and_then(|v| v.strip_suffix('\''))
        .filter(|v| !v.contains('\''))
        .ok_or_else(|| {
            FuzzyError::parse(
                line,
                format!("{key}='<text>' in single quotes"),
                format!("{key}={value}"),
            )
        })
}

fn integer(line: usize, key: &str, value: &str) -> Result<usize, FuzzyError> {
    value.parse::<usize>().map_err(|_| {
        FuzzyError::parse(
            line,
            format!("{key}=<non-negative integer>"),
            format!("{key}={value}"),
        )
    })
}

fn count((line, value): (usize, &str), key: &str, min: usize) -> Result<usize, FuzzyError> {
    let n = integer(line, key, value)?;
    spec::check_count(key, n, min).map_err(|e| e.at_line(line))?;
    Ok(n)
}

fn method<M>(
    (line, value): (usize, &str),
    key: &str,
    from_name: fn(&str) -> Option<M>,
    allowed: fn() -> String,
) -> Result<M, FuzzyError> {
    let name = quoted(line, key, value)?;
    from_name(name).ok_or_else(|| FuzzyError::Invalid {
        line: Some(line),
        field: key.to_string(),
        value: format!("'{name}'"),
        allowed: allowed(),
    })
}

/// `[a b c]` (spaces and/or commas) → numbers.
fn numbers(line: usize, key: &str, value: &str) -> Result<Vec<f64>, FuzzyError> {
    let inner = value
        .strip_prefix('[')
        .and_then(|v| v.strip_suffix(']'))
        .ok_or_else(|| FuzzyError::parse(line, format!("{key} as [numbers]"), value))?;
    inner
        .split(|c: char| c.is_whitespace() || c == ',')
        .filter(|t| !t.is_empty())
        .map(|t| {
            t.parse::<f64>()
                .map_err(|_| FuzzyError::parse(line, format!("a number in {key}"), t))
        })
        .collect()
}

/// `'name':'type',[params]`.
fn mf_line(line: usize, field: &str, value: &str) -> Result<NamedMf, FuzzyError> {
    let expected = "'<name>':'<type>',[<params>]";
    let bad = || FuzzyError::parse(line, format!("{field}={expected}"), value);
    let rest = value.strip_prefix('\'').ok_or_else(bad)?;
    let (name, rest) = rest.split_once('\'').ok_or_else(bad)?;
    let rest = rest.trim_start().strip_prefix(':').ok_or_else(bad)?.trim_start();
    let rest = rest.strip_prefix('\'').ok_or_else(bad)?;
    let (type_name, rest) = rest.split_once('\'').ok_or_else(bad)?;
    let rest = rest.trim_start().strip_prefix(',').ok_or_else(bad)?.trim_start();
    spec::check_name(&format!("{field} name"), name).map_err(|e| e.at_line(line))?;
    let kind = MfKind::from_name(type_name).ok_or_else(|| FuzzyError::Invalid {
        line: Some(line),
        field: format!("{field} type"),
        value: format!("'{type_name}'"),
        allowed: MfKind::all_names(),
    })?;
    let params = numbers(line, field, rest)?;
    let mf = MembershipFunction::from_params_named(kind, &params, field).map_err(|e| e.at_line(line))?;
    Ok(NamedMf {
        name: name.to_string(),
        mf,
    })
}

/// `1 0, 2 (1) : 1`.
fn rule_line(line: usize, text: &str, n_in: usize, n_out: usize) -> Result<Rule, FuzzyError> {
    let expected =
        format!("a rule `<{n_in} input MF indices>, <{n_out} output MF indices> (<weight>) : <1|2>`");
    let bad = || FuzzyError::parse(line, expected.clone(), text);
    let (ants, rest) = text.split_once(',').ok_or_else(bad)?;
    let (cons, rest) = rest.split_once('(').ok_or_else(bad)?;
    let (weight, rest) = rest.split_once(')').ok_or_else(bad)?;
    let conn = rest.trim_start().strip_prefix(':').ok_or_else(bad)?.trim();
    let ints = |s: &str, n: usize| -> Result<Vec<i32>, FuzzyError> {
        let v = s
            .split_whitespace()
            .map(|t| t.parse::<i32>().map_err(|_| bad()))
            .collect::<Result<Vec<_>, _>>()?;
        if v.len() != n {
            return Err(bad());
        }
        Ok(v)
    };
    let antecedents = ints(ants, n_in)?;
    let consequents = ints(cons, n_out)?;
    let weight = weight.trim().parse::<f64>().map_err(|_| bad())?;
    let connection = conn
        .parse::<i64>()
        .ok()
        .and_then(Connection::from_code)
        .ok_or_else(|| FuzzyError::Invalid {
            line: Some(line),
            field: "rule connection".to_string(),
            value: conn.to_string(),
            allowed: "1 (AND) or 2 (OR)".to_string(),
        })?;
    Ok(Rule {
        antecedents,
        consequents,
        weight,
        connection,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn number_format_round_trips() {
        for v in [0.0, 1.0, -7.5, 0.02, 1e-7, 123456.789, 1e300, -2.2, 0.1 + 0.2] {
            let s = format_number(v);
            assert_eq!(s.parse::<f64>().ok(), Some(v), "{s}");
        }
        assert_eq!(format_number(100.0), "100");
        assert_eq!(format_number(-0.0), "0");
    }
}
