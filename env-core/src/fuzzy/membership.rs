//! Membership functions with MATLAB Fuzzy Logic Toolbox formulas.
//!
//! Each variant reproduces the MATLAB function of the same name (and the
//! toolbox's C evaluator `fis.c`), including the degenerate parameter cases
//! (`a == b` in `trimf`/`trapmf`, `a >= b` in `smf`/`zmf`, `b == 0` in
//! `gbellmf`). Parameters are stored in MATLAB's order.

use super::error::FuzzyError;

/// The membership-function type names of MATLAB's toolbox supported here.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum MfKind {
    /// `trimf`, params `[a b c]`.
    Trimf,
    /// `trapmf`, params `[a b c d]`.
    Trapmf,
    /// `gaussmf`, params `[sigma c]`.
    Gaussmf,
    /// `gauss2mf`, params `[sigma1 c1 sigma2 c2]`.
    Gauss2mf,
    /// `gbellmf`, params `[a b c]`.
    Gbellmf,
    /// `sigmf`, params `[a c]`.
    Sigmf,
    /// `dsigmf`, params `[a1 c1 a2 c2]`.
    Dsigmf,
    /// `psigmf`, params `[a1 c1 a2 c2]`.
    Psigmf,
    /// `smf`, params `[a b]`.
    Smf,
    /// `zmf`, params `[a b]`.
    Zmf,
    /// `pimf`, params `[a b c d]`.
    Pimf,
}

impl MfKind {
    /// Every supported type, in a fixed order.
    pub const ALL: [MfKind; 11] = [
        MfKind::Trimf,
        MfKind::Trapmf,
        MfKind::Gaussmf,
        MfKind::Gauss2mf,
        MfKind::Gbellmf,
        MfKind::Sigmf,
        MfKind::Dsigmf,
        MfKind::Psigmf,
        MfKind::Smf,
        MfKind::Zmf,
        MfKind::Pimf,
    ];

    /// The MATLAB function name, e.g. `"trimf"`.
    pub fn name(self) -> &'static str {
        match self {
            MfKind::Trimf => "trimf",
            MfKind::Trapmf => "trapmf",
            MfKind::Gaussmf => "gaussmf",
            MfKind::Gauss2mf => "gauss2mf",
            MfKind::Gbellmf => "gbellmf",
            MfKind::Sigmf => "sigmf",
            MfKind::Dsigmf => "dsigmf",
            MfKind::Psigmf => "psigmf",
            MfKind::Smf => "smf",
            MfKind::Zmf => "zmf",
            MfKind::Pimf => "pimf",
        }
    }

    /// Looks a type up by its MATLAB name.
    pub fn from_name(name: &str) -> Option<Self> {
        Self::ALL.into_iter().find(|k| k.name() == name)
    }

    /// Number of parameters MATLAB expects for this type.
    pub fn param_count(self) -> usize {
        match self {
            MfKind::Gaussmf | MfKind::Sigmf | MfKind::Smf | MfKind::Zmf => 2,
            MfKind::Trimf | MfKind::Gbellmf => 3,
            MfKind::Trapmf | MfKind::Gauss2mf | MfKind::Dsigmf | MfKind::Psigmf | MfKind::Pimf => 4,
        }
    }

    /// The comma-separated list of all type names (for error messages).
    pub(crate) fn all_names() -> String {
        Self::ALL.map(MfKind::name).join(", ")
    }
}

/// A membership function and its parameters (MATLAB order).
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum MembershipFunction {
    /// MATLAB `trimf(x, [a b c])`: triangle with feet `a`, `c` and peak `b`.
    Trimf([f64; 3]),
    /// MATLAB `trapmf(x, [a b c d])`: trapezoid with feet `a`, `d`, shoulders `b`, `c`.
    Trapmf([f64; 4]),
    /// MATLAB `gaussmf(x, [sigma c])`: `exp(-((x-c)/sigma)^2/2)`.
    Gaussmf([f64; 2]),
    /// MATLAB `gauss2mf(x, [sigma1 c1 sigma2 c2])`: left Gaussian below `c1`,
    /// right Gaussian above `c2`, 1 in between (product of the two sides).
    Gauss2mf([f64; 4]),
    /// MATLAB `gbellmf(x, [a b c])`: `1/(1+|(x-c)/a|^(2b))`.
    Gbellmf([f64; 3]),
    /// MATLAB `sigmf(x, [a c])`: `1/(1+exp(-a(x-c)))`.
    Sigmf([f64; 2]),
    /// MATLAB `dsigmf(x, [a1 c1 a2 c2])`: `|sigmf(x,[a1 c1]) - sigmf(x,[a2 c2])|`.
    Dsigmf([f64; 4]),
    /// MATLAB `psigmf(x, [a1 c1 a2 c2])`: `sigmf(x,[a1 c1]) * sigmf(x,[a2 c2])`.
    Psigmf([f64; 4]),
    /// MATLAB `smf(x, [a b])`: S-shaped piecewise quadratic from 0 at `a` to 1 at `b`.
    Smf([f64; 2]),
    /// MATLAB `zmf(x, [a b])`: Z-shaped piecewise quadratic from 1 at `a` to 0 at `b`.
    Zmf([f64; 2]),
    /// MATLAB `pimf(x, [a b c d])`: `smf(x,[a b]) * zmf(x,[c d])`.
    Pimf([f64; 4]),
}

impl MembershipFunction {
    /// Builds a membership function from a MATLAB type and parameter list,
    /// checking the parameter count and MATLAB's parameter conditions.
    pub fn from_params(kind: MfKind, params: &[f64]) -> Result<Self, FuzzyError> {
        Self::from_params_named(kind, params, kind.name())
    }

    /// [`Self::from_params`] with `field` naming the MF in errors.
    pub(crate) fn from_params_named(kind: MfKind, params: &[f64], field: &str) -> Result<Self, FuzzyError> {
        if params.len() != kind.param_count() {
            return Err(FuzzyError::invalid(
                format!("{field} parameter count"),
                params.len(),
                format!("exactly {} for {}", kind.param_count(), kind.name()),
            ));
        }
        let p2 = || [params[0], params[1]];
        let p3 = || [params[0], params[1], params[2]];
        let p4 = || [params[0], params[1], params[2], params[3]];
        let mf = match kind {
            MfKind::Trimf => Self::Trimf(p3()),
            MfKind::Trapmf => Self::Trapmf(p4()),
            MfKind::Gaussmf => Self::Gaussmf(p2()),
            MfKind::Gauss2mf => Self::Gauss2mf(p4()),
            MfKind::Gbellmf => Self::Gbellmf(p3()),
            MfKind::Sigmf => Self::Sigmf(p2()),
            MfKind::Dsigmf => Self::Dsigmf(p4()),
            MfKind::Psigmf => Self::Psigmf(p4()),
            MfKind::Smf => Self::Smf(p2()),
            MfKind::Zmf => Self::Zmf(p2()),
            MfKind::Pimf => Self::Pimf(p4()),
        };
        mf.check(field)?;
        Ok(mf)
    }

    /// The MATLAB type of this function.
    pub fn kind(&self) -> MfKind {
        match self {
            Self::Trimf(_) => MfKind::Trimf,
            Self::Trapmf(_) => MfKind::Trapmf,
            Self::Gaussmf(_) => MfKind::Gaussmf,
            Self::Gauss2mf(_) => MfKind::Gauss2mf,
            Self::Gbellmf(_) => MfKind::Gbellmf,
            Self::Sigmf(_) => MfKind::Sigmf,
            Self::Dsigmf(_) => MfKind::Dsigmf,
            Self::Psigmf(_) => MfKind::Psigmf,
            Self::Smf(_) => MfKind::Smf,
            Self::Zmf(_) => MfKind::Zmf,
            Self::Pimf(_) => MfKind::Pimf,
        }
    }

    /// The parameters in MATLAB order.
    pub fn params(&self) -> &[f64] {
        match self {
            Self::Gaussmf(p) | Self::Sigmf(p) | Self::Smf(p) | Self::Zmf(p) => p,
            Self::Trimf(p) | Self::Gbellmf(p) => p,
            Self::Trapmf(p) | Self::Gauss2mf(p) | Self::Dsigmf(p) | Self::Psigmf(p) | Self::Pimf(p) => p,
        }
    }

    /// Checks MATLAB's parameter conditions: all finite; `trimf` needs
    /// `a <= b <= c`, `trapmf` `a <= b <= c <= d`; `gaussmf`/`gauss2mf`
    /// need nonzero sigmas and `gbellmf` a nonzero `a`.
    pub(crate) fn check(&self, field: &str) -> Result<(), FuzzyError> {
        let p = self.params();
        let shown = || format_params(p);
        if p.iter().any(|v| !v.is_finite()) {
            return Err(FuzzyError::invalid(
                format!("{field} params"),
                shown(),
                "finite numbers",
            ));
        }
        let bad = |allowed: &str| {
            Err(FuzzyError::invalid(
                format!("{field} params ({})", self.kind().name()),
                shown(),
                allowed.to_string(),
            ))
        };
        match self {
            Self::Trimf([a, b, c]) if !(a <= b && b <= c) => bad("a <= b <= c"),
            Self::Trapmf([a, b, c, d]) if !(a <= b && b <= c && c <= d) => bad("a <= b <= c <= d"),
            Self::Gaussmf([s, _]) if *s == 0.0 => bad("sigma != 0"),
            Self::Gauss2mf([s1, _, s2, _]) if *s1 == 0.0 || *s2 == 0.0 => bad("sigma1 != 0 and sigma2 != 0"),
            Self::Gbellmf([a, _, _]) if *a == 0.0 => bad("a != 0"),
            _ => Ok(()),
        }
    }

    /// Membership degree of `x` (MATLAB's `<type>mf(x, params)`).
    #[inline]
    pub fn eval(&self, x: f64) -> f64 {
        match *self {
            Self::Trimf([a, b, c]) => trimf(x, a, b, c),
            Self::Trapmf([a, b, c, d]) => trapmf(x, a, b, c, d),
            Self::Gaussmf([s, c]) => gaussmf(x, s, c),
            Self::Gauss2mf([s1, c1, s2, c2]) => {
                let left = if x >= c1 { 1.0 } else { gaussmf(x, s1, c1) };
                let right = if x <= c2 { 1.0 } else { gaussmf(x, s2, c2) };
                left * right
            }
            Self::Gbellmf([a, b, c]) => gbellmf(x, a, b, c),
            Self::Sigmf([a, c]) => sigmf(x, a, c),
            Self::Dsigmf([a1, c1, a2, c2]) => (sigmf(x, a1, c1) - sigmf(x, a2, c2)).abs(),
            Self::Psigmf([a1, c1, a2, c2]) => sigmf(x, a1, c1) * sigmf(x, a2, c2),
            Self::Smf([a, b]) => smf(x, a, b),
            Self::Zmf([a, b]) => zmf(x, a, b),
            Self::Pimf([a, b, c, d]) => smf(x, a, b) * zmf(x, c, d),
        }
    }
}

/// Formats parameters as MATLAB's `[a b c]`.
pub(crate) fn format_params(p: &[f64]) -> String {
    let parts: Vec<String> = p.iter().map(|v| super::fis::format_number(*v)).collect();
    format!("[{}]", parts.join(" "))
}

#[inline]
fn indicator(cond: bool) -> f64 {
    if cond {
        1.0
    } else {
        0.0
    }
}

#[inline]
fn trimf(x: f64, a: f64, b: f64, c: f64) -> f64 {
    if a == b && b == c {
        indicator(x == a)
    } else if a == b {
        if b <= x && x <= c {
            (c - x) / (c - b)
        } else {
            0.0
        }
    } else if b == c {
        if a <= x && x <= b {
            (x - a) / (b - a)
        } else {
            0.0
        }
    } else {
        ((x - a) / (b - a)).min((c - x) / (c - b)).max(0.0)
    }
}

#[inline]
fn trapmf(x: f64, a: f64, b: f64, c: f64, d: f64) -> f64 {
    let rise = if b <= x {
        1.0
    } else if x < a || a == b {
        0.0
    } else {
        (x - a) / (b - a)
    };
    let fall = if x <= c {
        1.0
    } else if d < x || c == d {
        0.0
    } else {
        (d - x) / (d - c)
    };
    rise.min(fall)
}

#[inline]
fn gaussmf(x: f64, sigma: f64, c: f64) -> f64 {
    let t = (x - c) / sigma;
    (-(t * t) / 2.0).exp()
}

#[inline]
fn gbellmf(x: f64, a: f64, b: f64, c: f64) -> f64 {
    let t = (x - c) / a;
    let t2 = t * t;
    if t2 == 0.0 && b == 0.0 {
        0.5
    } else if t2 == 0.0 && b < 0.0 {
        0.0
    } else {
        1.0 / (1.0 + t2.powf(b))
    }
}

#[inline]
fn sigmf(x: f64, a: f64, c: f64) -> f64 {
    1.0 / (1.0 + (-a * (x - c)).exp())
}

#[inline]
fn smf(x: f64, a: f64, b: f64) -> f64 {
    if a >= b {
        return indicator(x >= (a + b) / 2.0);
    }
    if x <= a {
        0.0
    } else if x <= (a + b) / 2.0 {
        let t = (x - a) / (b - a);
        2.0 * (t * t)
    } else if x <= b {
        let t = (b - x) / (b - a);
        1.0 - 2.0 * (t * t)
    } else {
        1.0
    }
}

#[inline]
fn zmf(x: f64, a: f64, b: f64) -> f64 {
    if a >= b {
        return indicator(x <= (a + b) / 2.0);
    }
    if x <= a {
        1.0
    } else if x <= (a + b) / 2.0 {
        let t = (x - a) / (b - a);
        1.0 - 2.0 * (t * t)
    } else if x <= b {
        let t = (b - x) / (b - a);
        2.0 * (t * t)
    } else {
        0.0
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn mf(kind: MfKind, p: &[f64]) -> MembershipFunction {
        MembershipFunction::from_params(kind, p).expect("valid test params")
    }

    #[test]
    fn names_round_trip_and_counts() {
        for k in MfKind::ALL {
            assert_eq!(MfKind::from_name(k.name()), Some(k));
        }
        assert_eq!(MfKind::from_name("linear"), None);
        assert_eq!(MfKind::Pimf.param_count(), 4);
    }

    #[test]
    fn trimf_degenerate_cases() {
        let left = mf(MfKind::Trimf, &[0.0, 0.0, 2.0]);
        assert_eq!(left.eval(0.0), 1.0);
        assert_eq!(left.eval(-0.1), 0.0);
        assert_eq!(left.eval(1.0), 0.5);
        let spike = mf(MfKind::Trimf, &[1.0, 1.0, 1.0]);
        assert_eq!(spike.eval(1.0), 1.0);
        assert_eq!(spike.eval(1.0 + 1e-12), 0.0);
    }

    #[test]
    fn rejects_bad_params() {
        assert!(MembershipFunction::from_params(MfKind::Trimf, &[2.0, 1.0, 3.0]).is_err());
        assert!(MembershipFunction::from_params(MfKind::Gaussmf, &[0.0, 1.0]).is_err());
        assert!(MembershipFunction::from_params(MfKind::Gbellmf, &[0.0, 1.0, 1.0]).is_err());
        assert!(MembershipFunction::from_params(MfKind::Trapmf, &[0.0, 1.0, 2.0]).is_err());
        assert!(MembershipFunction::from_params(MfKind::Sigmf, &[f64::NAN, 1.0]).is_err());
    }
}
