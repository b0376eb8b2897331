//! Discrete defuzzification, as MATLAB's `defuzz(x, mf, type)` and the
//! toolbox's C evaluator (`fis.c`) compute it on the sampled output set.

use super::ops::DefuzzMethod;

/// Defuzzifies the sampled fuzzy set `mu` over the points `x`
/// (MATLAB `defuzz(x, mf, type)`).
///
/// - `Centroid`: `Σ μᵢxᵢ / Σ μᵢ`, sums taken in sample order.
/// - `Bisector`: the first `xₖ` at which the running sum `μ₀ + … + μₖ`
///   reaches (`>=`) half of the total `Σ μᵢ`.
/// - `Mom`: the mean of the `xᵢ` where `μᵢ` equals the maximum.
/// - `Som` / `Lom`: among those maximising `xᵢ`, the one of smallest /
///   largest magnitude `|xᵢ|` (MATLAB compares absolute values; on ties of
///   magnitude the first, i.e. leftmost, wins).
///
/// Returns `None` when the slices are empty or of different lengths, or when
/// the total `Σ μᵢ` is zero (MATLAB then falls back to the middle of the
/// output range; [`super::FuzzySystem`] does that and flags it).
pub fn defuzzify(method: DefuzzMethod, x: &[f64], mu: &[f64]) -> Option<f64> {
    if x.len() != mu.len() || x.is_empty() {
        return None;
    }
    let total: f64 = mu.iter().fold(0.0, |acc, &m| acc + m);
    if total == 0.0 || !total.is_finite() {
        return None;
    }
    Some(match method {
        DefuzzMethod::Centroid => {
            let moment = x.iter().zip(mu).fold(0.0, |acc, (&xi, &mi)| acc + mi * xi);
            moment / total
        }
        DefuzzMethod::Bisector => {
            let half = total / 2.0;
            let mut running = 0.0;
            let mut k = x.len() - 1;
            for (i, &m) in mu.iter().enumerate() {
                running += m;
                if running >= half {
                    k = i;
                    break;
                }
            }
            x[k]
        }
        DefuzzMethod::Mom => {
            let peak = max_of(mu);
            let (sum, count) = x
                .iter()
                .zip(mu)
                .filter(|(_, &m)| m == peak)
                .fold((0.0, 0usize), |(s, c), (&xi, _)| (s + xi, c + 1));
            sum / count as f64
        }
        DefuzzMethod::Som => pick_by_magnitude(x, mu, |cand, best| cand < best),
        DefuzzMethod::Lom => pick_by_magnitude(x, mu, |cand, best| cand > best),
    })
}

fn max_of(mu: &[f64]) -> f64 {
    mu.iter().fold(f64::NEG_INFINITY, |acc, &m| acc.max(m))
}

/// The maximising sample whose `|x|` is preferred by `better` (strict, so the
/// first one wins ties).
fn pick_by_magnitude(x: &[f64], mu: &[f64], better: impl Fn(f64, f64) -> bool) -> f64 {
    let peak = max_of(mu);
    let mut best: Option<f64> = None;
    for (&xi, &mi) in x.iter().zip(mu) {
        if mi == peak && best.is_none_or(|b| better(xi.abs(), b.abs())) {
            best = Some(xi);
        }
    }
    best.unwrap_or(x[0])
}

#[cfg(test)]
mod tests {
    use super::*;

    const X: [f64; 5] = [-1.0, -0.5, 0.0, 0.5, 1.0];

    #[test]
    fn matlab_answers_example() {
        // MATLAB Answers 368956: defuzz(-1:0.5:1, [0.1 0.8 0.8 0.8 0.1], ...)
        // gives som = 0, lom = -0.5, mom = 0.
        let mu = [0.1, 0.8, 0.8, 0.8, 0.1];
        assert_eq!(defuzzify(DefuzzMethod::Som, &X, &mu), Some(0.0));
        assert_eq!(defuzzify(DefuzzMethod::Lom, &X, &mu), Some(-0.5));
        assert_eq!(defuzzify(DefuzzMethod::Mom, &X, &mu), Some(0.0));
    }

    #[test]
    fn centroid_and_bisector_by_hand() {
        let mu = [0.0, 0.0, 1.0, 1.0, 0.0];
        assert_eq!(defuzzify(DefuzzMethod::Centroid, &X, &mu), Some(0.25));
        // running sums 0,0,1,2: half of 2 is reached at x = 0.
        assert_eq!(defuzzify(DefuzzMethod::Bisector, &X, &mu), Some(0.0));
        let mu = [0.2, 0.2, 0.2, 0.2, 1.0];
        // total 1.8, half 0.9: running 0.2,0.4,0.6,0.8,1.8 -> x = 1.
        assert_eq!(defuzzify(DefuzzMethod::Bisector, &X, &mu), Some(1.0));
        assert_eq!(defuzzify(DefuzzMethod::Lom, &X, &mu), Some(1.0));
    }

    #[test]
    fn zero_area_and_bad_shapes() {
        assert_eq!(defuzzify(DefuzzMethod::Centroid, &X, &[0.0; 5]), None);
        assert_eq!(defuzzify(DefuzzMethod::Mom, &X, &[0.0; 4]), None);
        assert_eq!(defuzzify(DefuzzMethod::Som, &[], &[]), None);
    }
}
