//! The fuzzy operators: AND, OR, implication, aggregation and the choice of
//! defuzzifier, with MATLAB's method names (`AndMethod='min'` etc.).

/// Declares a method enum with MATLAB names, `ALL`, `name`, `from_name`.
macro_rules! method_enum {
    ($(#[$meta:meta])* $name:ident { $($(#[$vmeta:meta])* $variant:ident => $text:literal),+ $(,)? }) => {
        $(#[$meta])*
        #[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
        pub enum $name {
            $($(#[$vmeta])* $variant),+
        }

        impl $name {
            /// Every method, in declaration order.
            pub const ALL: &'static [$name] = &[$($name::$variant),+];

            /// The MATLAB method name as written in `.fis` files.
            pub fn name(self) -> &'static str {
                match self {
                    $($name::$variant => $text),+
                }
            }

            /// Looks a method up by its MATLAB name.
            pub fn from_name(text: &str) -> Option<Self> {
                Self::ALL.iter().copied().find(|m| m.name() == text)
            }

            /// The allowed names, comma separated (for error messages).
            pub(crate) fn allowed() -> String {
                Self::ALL.iter().map(|m| m.name()).collect::<Vec<_>>().join(", ")
            }
        }
    };
}

method_enum! {
    /// T-norm combining the antecedents of an AND rule (MATLAB `AndMethod`).
    AndMethod {
        /// `min(a, b)`.
        Min => "min",
        /// `a * b` (MATLAB `prod`).
        Prod => "prod",
    }
}

method_enum! {
    /// T-conorm combining the antecedents of an OR rule (MATLAB `OrMethod`).
    OrMethod {
        /// `max(a, b)`.
        Max => "max",
        /// `a + b - a*b` (MATLAB `probor`).
        Probor => "probor",
    }
}

method_enum! {
    /// How a rule's firing strength shapes its consequent (MATLAB `ImpMethod`).
    ImpMethod {
        /// Clip the consequent at the firing strength: `min(w, mu)`.
        Min => "min",
        /// Scale the consequent: `w * mu` (MATLAB `prod`).
        Prod => "prod",
    }
}

method_enum! {
    /// How the rules' output sets are combined (MATLAB `AggMethod`).
    AggMethod {
        /// Pointwise `max`.
        Max => "max",
        /// Pointwise sum (may exceed 1).
        Sum => "sum",
        /// Pointwise probabilistic OR `a + b - a*b`.
        Probor => "probor",
    }
}

method_enum! {
    /// Defuzzification method (MATLAB `DefuzzMethod`, see [`super::defuzzify`]).
    DefuzzMethod {
        /// Centroid `Σ μᵢxᵢ / Σ μᵢ`.
        Centroid => "centroid",
        /// First sample where the running sum of μ reaches half the total.
        Bisector => "bisector",
        /// Mean of the samples where μ is maximal.
        Mom => "mom",
        /// Maximising sample of smallest magnitude |x| (MATLAB `som`).
        Som => "som",
        /// Maximising sample of largest magnitude |x| (MATLAB `lom`).
        Lom => "lom",
    }
}

/// MATLAB's `probor(a, b) = a + b - a*b`.
#[inline]
pub fn probor(a: f64, b: f64) -> f64 {
    a + b - a * b
}

impl AndMethod {
    /// Applies the t-norm (MATLAB `min` / `prod`).
    #[inline]
    pub fn apply(self, a: f64, b: f64) -> f64 {
        match self {
            AndMethod::Min => a.min(b),
            AndMethod::Prod => a * b,
        }
    }
}

impl OrMethod {
    /// Applies the t-conorm (MATLAB `max` / `probor`).
    #[inline]
    pub fn apply(self, a: f64, b: f64) -> f64 {
        match self {
            OrMethod::Max => a.max(b),
            OrMethod::Probor => probor(a, b),
        }
    }
}

impl ImpMethod {
    /// Implication of firing strength `w` on consequent degree `mu`.
    #[inline]
    pub fn apply(self, w: f64, mu: f64) -> f64 {
        match self {
            ImpMethod::Min => w.min(mu),
            ImpMethod::Prod => w * mu,
        }
    }
}

impl AggMethod {
    /// Aggregates an accumulated degree `acc` with a rule's degree `v`.
    #[inline]
    pub fn apply(self, acc: f64, v: f64) -> f64 {
        match self {
            AggMethod::Max => acc.max(v),
            AggMethod::Sum => acc + v,
            AggMethod::Probor => probor(acc, v),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn operators_by_hand() {
        assert_eq!(AndMethod::Min.apply(0.3, 0.6), 0.3);
        assert_eq!(AndMethod::Prod.apply(0.5, 0.6), 0.3);
        assert_eq!(OrMethod::Max.apply(0.3, 0.6), 0.6);
        assert!((OrMethod::Probor.apply(0.5, 0.6) - 0.8).abs() < 1e-15);
        assert_eq!(ImpMethod::Min.apply(0.4, 0.9), 0.4);
        assert!((ImpMethod::Prod.apply(0.4, 0.5) - 0.2).abs() < 1e-15);
        assert_eq!(AggMethod::Sum.apply(0.75, 0.5), 1.25);
        assert!((AggMethod::Probor.apply(0.5, 0.5) - 0.75).abs() < 1e-15);
        assert_eq!(AggMethod::Max.apply(0.5, 0.2), 0.5);
    }

    #[test]
    fn names() {
        assert_eq!(DefuzzMethod::from_name("bisector"), Some(DefuzzMethod::Bisector));
        assert_eq!(AggMethod::from_name("probor"), Some(AggMethod::Probor));
        assert_eq!(AndMethod::from_name("max"), None);
        assert_eq!(DefuzzMethod::allowed(), "centroid, bisector, mom, som, lom");
    }
}
