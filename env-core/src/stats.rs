//! Aggregate statistics for evaluating controllers over a benchmark suite,
//! following rliable (R. Agarwal, M. Schwarzer, P. S. Castro, A. Courville,
//! M. G. Bellemare, *Deep Reinforcement Learning at the Edge of the
//! Statistical Precipice*, NeurIPS 2021): the strata are the scenarios, the
//! samples the episodes (one per seed) of a scenario.
//!
//! # Point estimates
//! For values `x_1 ≤ … ≤ x_n` (sorted; every value finite):
//! - mean: `(1/n) Σ x_i`;
//! - median: `x_{(n+1)/2}` for odd `n`, `(x_{n/2} + x_{n/2+1}) / 2` for
//!   even `n` (as `numpy.median`);
//! - interquartile mean ([`iqm`]): with `k = ⌊n/4⌋`, the mean of
//!   `x_{k+1} … x_{n−k}`, i.e. `n − 2k` values; exactly
//!   `scipy.stats.trim_mean(x, 0.25)` (for `n ≤ 3` it is the mean).
//!
//! A statistic of stratified data is the statistic of all the values of all
//! the strata pooled (rliable's aggregate over a runs × tasks score matrix).
//!
//! # Stratified bootstrap ([`stratified_bootstrap`])
//! Each of the `reps` resamples draws, in each stratum `s` of `n_s` values,
//! `n_s` values uniformly with replacement; the statistic is computed over
//! the pooled resample. The interval is the percentile interval of these
//! `reps` statistics `t_(1) ≤ … ≤ t_(reps)`: the quantiles at
//! `α = (1 − confidence)/2` and `1 − α`, each by linear interpolation
//! between order statistics (`numpy.percentile`'s default `linear` method):
//! `h = (reps − 1) q`, `Q(q) = t_(⌊h⌋+1) + (h − ⌊h⌋) (t_(⌊h⌋+2) − t_(⌊h⌋+1))`.
//! The point estimate is the statistic of the data itself, which a
//! percentile interval need not contain (skewed statistics, tiny samples).
//!
//! # Probability of improvement ([`probability_of_improvement`])
//! For strata `s = 1 … S` with values `x_{s,1..n_s}` (controller X) and
//! `y_{s,1..m_s}` (controller Y):
//! `P(X > Y) = (1/S) Σ_s (1/(n_s m_s)) Σ_i Σ_j ([x_{s,i} > y_{s,j}] + ½ [x_{s,i} = y_{s,j}])`,
//! the Mann–Whitney `U / (n m)` of each stratum averaged over the strata.
//! Its interval is the percentile interval above, each resample drawing the
//! `x` and the `y` values of each stratum independently with replacement.
//! Computed exactly in integer arithmetic (`2U` counted by a merge of the
//! sorted values), then divided once.
//!
//! # Determinism
//! The draws come from `ChaCha8Rng::seed_from_u64(seed)`, stratum by
//! stratum (for the probability of improvement: the `x` values, then the
//! `y` values of a stratum), each draw `random_range(0..n_s)` into the
//! stratum's values sorted ascending: a result depends on the seed and on
//! the multiset of values of each stratum only (not on their order), and
//! is the same on every platform.
//!
//! # Cost
//! No allocation per resample: the values are sorted once, and a resample is
//! a vector of multiplicities of the sorted values (reused), from which each
//! statistic is one pass. `reps` resamples of `N` values cost
//! `O(reps · N)` draws and additions, plus one sort of the `reps` statistics.

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};
use thiserror::Error;

/// Largest number of bootstrap resamples.
pub const MAX_REPS: usize = 1_000_000;
/// rliable's and the Python wrapper's default number of resamples.
pub const DEFAULT_REPS: usize = 2000;
/// The Python wrapper's default confidence level of the intervals.
pub const DEFAULT_CONFIDENCE: f64 = 0.95;

/// An invalid argument of a statistic. Every message names the argument,
/// the value and what is allowed.
#[derive(Clone, Debug, PartialEq, Error)]
pub enum StatsError {
    /// No values (or no strata) where at least one is needed.
    #[error("{what} is empty; at least one {needed} is needed")]
    Empty {
        /// The argument, e.g. `x`, `strata` or `strata[2]`.
        what: String,
        /// `value` or `stratum`.
        needed: &'static str,
    },
    /// A NaN or infinite value.
    #[error("{what}[{index}] = {value} is not finite; allowed: finite values")]
    NotFinite {
        /// The argument, e.g. `x` or `strata[2]`.
        what: String,
        /// Index of the value in it.
        index: usize,
        /// The value.
        value: f64,
    },
    /// A scalar argument outside its range.
    #[error("{field} = {value} is outside the allowed range {allowed}")]
    OutOfRange {
        /// The argument, e.g. `reps`, `confidence`, `low`.
        field: &'static str,
        /// The value given.
        value: f64,
        /// The allowed range.
        allowed: String,
    },
    /// The two controllers' data have different numbers of strata.
    #[error(
        "x_strata has {x} strata and y_strata has {y}; both need one stratum per scenario, in the same order"
    )]
    StrataMismatch {
        /// Strata of `x_strata`.
        x: usize,
        /// Strata of `y_strata`.
        y: usize,
    },
    /// A statistic name that is not `mean`, `median` or `iqm`.
    #[error("statistic = {name:?} is not a known statistic; allowed: \"mean\", \"median\", \"iqm\"")]
    UnknownStatistic {
        /// The name given.
        name: String,
    },
    /// Finite inputs whose result overflows `f64` (magnitudes near `1e308`).
    #[error("{what} = {value} overflows: the inputs' magnitudes are too large for f64")]
    Overflow {
        /// What overflowed.
        what: &'static str,
        /// The non-finite result.
        value: f64,
    },
}

/// Which statistic of the pooled values is estimated (module docs).
/// Serialized in snake case: `"mean"`, `"median"`, `"iqm"`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Statistic {
    /// Arithmetic mean.
    Mean,
    /// Median (mean of the two middle values for an even count).
    Median,
    /// Interquartile mean: 25 % trimmed from each end ([`iqm`]).
    Iqm,
}

impl Statistic {
    /// Every statistic, in declaration order.
    pub const ALL: [Statistic; 3] = [Statistic::Mean, Statistic::Median, Statistic::Iqm];

    /// The snake-case name (`mean`, `median`, `iqm`).
    pub fn name(self) -> &'static str {
        match self {
            Statistic::Mean => "mean",
            Statistic::Median => "median",
            Statistic::Iqm => "iqm",
        }
    }

    /// The statistic of a snake-case name (exact match).
    pub fn from_name(name: &str) -> Result<Self, StatsError> {
        Statistic::ALL
            .into_iter()
            .find(|s| s.name() == name)
            .ok_or_else(|| StatsError::UnknownStatistic {
                name: name.to_owned(),
            })
    }

    /// The statistic of `x` (errors on empty or non-finite input, named `x`).
    pub fn of(self, x: &[f64]) -> Result<f64, StatsError> {
        check_values("x", x)?;
        let mut sorted = x.to_vec();
        sorted.sort_unstable_by(f64::total_cmp);
        let ones = vec![1usize; sorted.len()];
        finite(
            "statistic",
            weighted_statistic(self, &sorted, &ones, sorted.len()),
        )
    }
}

/// A point estimate and its confidence interval `[lo, hi]` (`lo ≤ hi`; the
/// point may lie outside a percentile interval, see the module docs).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Interval {
    /// The statistic of the data.
    pub point: f64,
    /// Lower bound: for a bootstrap, its `(1 − confidence)/2` quantile; for a
    /// rate, the lower end of its score interval ([`crate::proportions`]).
    pub lo: f64,
    /// Upper bound: for a bootstrap, its `1 − (1 − confidence)/2` quantile;
    /// for a rate, the upper end of its score interval.
    pub hi: f64,
}

/// Interquartile mean of `x`, exactly `scipy.stats.trim_mean(x, 0.25)`:
/// sort, drop `⌊n/4⌋` values at each end, mean of the `n − 2⌊n/4⌋` left.
///
/// Errors: `x` empty, or a value not finite.
pub fn iqm(x: &[f64]) -> Result<f64, StatsError> {
    Statistic::Iqm.of(x)
}

/// `statistic` of all the values of `strata` pooled, with the percentile
/// interval of `reps` stratified bootstrap resamples at level `confidence`
/// (module docs), the draws seeded by `seed`.
///
/// Errors: `reps` outside `1..=1_000_000`, `confidence` outside `(0, 1)`,
/// no strata, an empty stratum, a value not finite (named `strata[s][i]`).
pub fn stratified_bootstrap(
    strata: &[&[f64]],
    statistic: Statistic,
    reps: usize,
    confidence: f64,
    seed: u64,
) -> Result<Interval, StatsError> {
    check_reps(reps)?;
    let q_lo = lower_quantile(confidence)?;
    let pooled = Pooled::new("strata", strata)?;
    let total = pooled.sorted.len();

    let mut counts = vec![1usize; total];
    let point = finite(
        "point",
        weighted_statistic(statistic, &pooled.sorted, &counts, total),
    )?;

    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut stats = Vec::with_capacity(reps);
    for _ in 0..reps {
        counts.fill(0);
        for s in 0..pooled.offsets.len() - 1 {
            let (start, end) = (pooled.offsets[s], pooled.offsets[s + 1]);
            let positions = &pooled.position[start..end];
            for _ in start..end {
                counts[positions[rng.random_range(0..end - start)]] += 1;
            }
        }
        stats.push(weighted_statistic(statistic, &pooled.sorted, &counts, total));
    }
    interval(point, stats, q_lo)
}

/// Probability that controller X beats controller Y on a scenario picked
/// uniformly: the mean over the strata of `P(X > Y) + ½ P(X = Y)` over all
/// pairs of a stratum (Mann–Whitney `U / (n m)`), with the percentile
/// interval of `reps` stratified bootstrap resamples (the `x` and the `y`
/// values of each stratum resampled independently) at level `confidence`.
/// Stratum `s` of `x_strata` and of `y_strata` must be the same scenario.
///
/// Errors: different numbers of strata, and those of [`stratified_bootstrap`]
/// (values named `x_strata[s][i]` or `y_strata[s][i]`).
pub fn probability_of_improvement(
    x_strata: &[&[f64]],
    y_strata: &[&[f64]],
    reps: usize,
    confidence: f64,
    seed: u64,
) -> Result<Interval, StatsError> {
    check_reps(reps)?;
    let q_lo = lower_quantile(confidence)?;
    let xs = SortedStrata::new("x_strata", x_strata)?;
    let ys = SortedStrata::new("y_strata", y_strata)?;
    if xs.len() != ys.len() {
        return Err(StatsError::StrataMismatch {
            x: xs.len(),
            y: ys.len(),
        });
    }

    let mut cx = vec![1usize; xs.values.len()];
    let mut cy = vec![1usize; ys.values.len()];
    let point = mean_pair_score(&xs, &cx, &ys, &cy);

    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut stats = Vec::with_capacity(reps);
    for _ in 0..reps {
        cx.fill(0);
        cy.fill(0);
        for s in 0..xs.len() {
            xs.draw(s, &mut cx, &mut rng);
            ys.draw(s, &mut cy, &mut rng);
        }
        stats.push(mean_pair_score(&xs, &cx, &ys, &cy));
    }
    interval(point, stats, q_lo)
}

/// Normalized score `100 (x − low) / (high − low)`: 0 at `low`, 100 at
/// `high` (`high < low` is allowed, for scores where lower is better).
///
/// Errors: a non-finite argument, `high == low`, or an overflowing result.
pub fn normalized_score(x: f64, low: f64, high: f64) -> Result<f64, StatsError> {
    check_range_ends(low, high)?;
    normalize_one(x, low, high)
}

/// [`normalized_score`] of every value of `x` (errors name `x[i]`).
pub fn normalized_scores(x: &[f64], low: f64, high: f64) -> Result<Vec<f64>, StatsError> {
    check_range_ends(low, high)?;
    for (index, &value) in x.iter().enumerate() {
        if !value.is_finite() {
            return Err(StatsError::NotFinite {
                what: "x".into(),
                index,
                value,
            });
        }
    }
    x.iter().map(|&v| normalize_one(v, low, high)).collect()
}

fn check_range_ends(low: f64, high: f64) -> Result<(), StatsError> {
    for (field, value) in [("low", low), ("high", high)] {
        if !value.is_finite() {
            return Err(StatsError::OutOfRange {
                field,
                value,
                allowed: "(finite values)".into(),
            });
        }
    }
    if high == low {
        return Err(StatsError::OutOfRange {
            field: "high",
            value: high,
            allowed: format!("(any finite value other than low = {low})"),
        });
    }
    finite("high - low", high - low).map(|_| ())
}

fn normalize_one(x: f64, low: f64, high: f64) -> Result<f64, StatsError> {
    if !x.is_finite() {
        return Err(StatsError::OutOfRange {
            field: "x",
            value: x,
            allowed: "(finite values)".into(),
        });
    }
    finite("normalized score", 100.0 * (x - low) / (high - low))
}

fn check_reps(reps: usize) -> Result<(), StatsError> {
    if (1..=MAX_REPS).contains(&reps) {
        Ok(())
    } else {
        Err(StatsError::OutOfRange {
            field: "reps",
            value: reps as f64,
            allowed: format!("1..={MAX_REPS}"),
        })
    }
}

/// `(1 − confidence)/2`, after checking `confidence ∈ (0, 1)`.
fn lower_quantile(confidence: f64) -> Result<f64, StatsError> {
    if confidence > 0.0 && confidence < 1.0 {
        Ok((1.0 - confidence) / 2.0)
    } else {
        Err(StatsError::OutOfRange {
            field: "confidence",
            value: confidence,
            allowed: "(0, 1), exclusive".into(),
        })
    }
}

fn check_values(what: &str, x: &[f64]) -> Result<(), StatsError> {
    if x.is_empty() {
        return Err(StatsError::Empty {
            what: what.to_owned(),
            needed: "value",
        });
    }
    match x.iter().position(|v| !v.is_finite()) {
        Some(index) => Err(StatsError::NotFinite {
            what: what.to_owned(),
            index,
            value: x[index],
        }),
        None => Ok(()),
    }
}

fn check_strata(what: &str, strata: &[&[f64]]) -> Result<(), StatsError> {
    if strata.is_empty() {
        return Err(StatsError::Empty {
            what: what.to_owned(),
            needed: "stratum",
        });
    }
    for (s, x) in strata.iter().enumerate() {
        check_values(&format!("{what}[{s}]"), x)?;
    }
    Ok(())
}

fn finite(what: &'static str, value: f64) -> Result<f64, StatsError> {
    if value.is_finite() {
        Ok(value)
    } else {
        Err(StatsError::Overflow { what, value })
    }
}

/// Sorts the bootstrap statistics and returns the percentile interval.
fn interval(point: f64, mut stats: Vec<f64>, q_lo: f64) -> Result<Interval, StatsError> {
    stats.sort_unstable_by(f64::total_cmp);
    let lo = finite("lo", percentile_sorted(&stats, q_lo))?;
    let hi = finite("hi", percentile_sorted(&stats, 1.0 - q_lo))?;
    Ok(Interval { point, lo, hi })
}

/// The `q` quantile (`q ∈ [0, 1]`) of sorted non-empty `v`, numpy's
/// `linear` method (and its interpolation formula).
fn percentile_sorted(v: &[f64], q: f64) -> f64 {
    let h = (v.len() - 1) as f64 * q;
    let i = (h.floor() as usize).min(v.len() - 1);
    if i + 1 >= v.len() {
        return v[v.len() - 1];
    }
    let (a, b, t) = (v[i], v[i + 1], h - i as f64);
    let diff = b - a;
    if !diff.is_finite() {
        return (1.0 - t) * a + t * b;
    }
    if t >= 0.5 {
        b - diff * (1.0 - t)
    } else {
        a + diff * t
    }
}

/// The statistic of the multiset holding `counts[i]` copies of `sorted[i]`
/// (`sorted` ascending, `total = Σ counts ≥ 1`).
fn weighted_statistic(statistic: Statistic, sorted: &[f64], counts: &[usize], total: usize) -> f64 {
    match statistic {
        Statistic::Mean => rank_mean(sorted, counts, 0, total),
        Statistic::Iqm => {
            let k = total / 4;
            rank_mean(sorted, counts, k, total - k)
        }
        Statistic::Median => {
            let (a, b) = ((total - 1) / 2, total / 2);
            let (mut va, mut cum) = (f64::NAN, 0usize);
            for (&v, &c) in sorted.iter().zip(counts) {
                let next = cum + c;
                if a >= cum && a < next {
                    va = v;
                }
                if b < next {
                    return if a == b { v } else { midpoint(va, v) };
                }
                cum = next;
            }
            f64::NAN // unreachable: `b < total`
        }
    }
}

fn midpoint(a: f64, b: f64) -> f64 {
    let m = (a + b) / 2.0;
    if m.is_finite() {
        m
    } else {
        a / 2.0 + b / 2.0
    }
}

/// Mean of the values of ranks `first..end` (0-based) of the multiset
/// (`counts[i]` copies of `sorted[i]`); summed in sorted order, rescaled
/// first if the plain sum overflows.
fn rank_mean(sorted: &[f64], counts: &[usize], first: usize, end: usize) -> f64 {
    let n = (end - first) as f64;
    let sum = rank_sum(sorted, counts, first, end, 1.0);
    if sum.is_finite() {
        sum / n
    } else {
        rank_sum(sorted, counts, first, end, 1.0 / n)
    }
}

fn rank_sum(sorted: &[f64], counts: &[usize], first: usize, end: usize, scale: f64) -> f64 {
    let (mut sum, mut cum) = (0.0, 0usize);
    for (&v, &c) in sorted.iter().zip(counts) {
        if cum >= end {
            break;
        }
        let next = cum + c;
        let overlap = next.min(end).saturating_sub(cum.max(first));
        if overlap > 0 {
            sum += overlap as f64 * scale * v;
        }
        cum = next;
    }
    sum
}

/// The values of all strata sorted together, and where each stratum's
/// values (sorted within the stratum) sit in that order.
struct Pooled {
    /// Every value, ascending.
    sorted: Vec<f64>,
    /// `position[offsets[s] + j]`: index in `sorted` of the `j`-th smallest
    /// value of stratum `s`.
    position: Vec<usize>,
    /// Start of each stratum in `position`, and the total at the end.
    offsets: Vec<usize>,
}

impl Pooled {
    fn new(what: &str, strata: &[&[f64]]) -> Result<Self, StatsError> {
        check_strata(what, strata)?;
        let mut offsets = Vec::with_capacity(strata.len() + 1);
        let mut tagged = Vec::new(); // (value, index in the per-stratum sorted order)
        for x in strata {
            offsets.push(tagged.len());
            let mut sorted = x.to_vec();
            sorted.sort_unstable_by(f64::total_cmp);
            let base = tagged.len();
            tagged.extend(sorted.into_iter().enumerate().map(|(j, v)| (v, base + j)));
        }
        offsets.push(tagged.len());
        tagged.sort_unstable_by(|a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)));
        let mut position = vec![0; tagged.len()];
        for (rank, &(_, slot)) in tagged.iter().enumerate() {
            position[slot] = rank;
        }
        Ok(Pooled {
            sorted: tagged.into_iter().map(|(v, _)| v).collect(),
            position,
            offsets,
        })
    }
}

/// Strata each sorted ascending, stored end to end.
struct SortedStrata {
    values: Vec<f64>,
    offsets: Vec<usize>,
}

impl SortedStrata {
    fn new(what: &str, strata: &[&[f64]]) -> Result<Self, StatsError> {
        check_strata(what, strata)?;
        let mut values = Vec::new();
        let mut offsets = vec![0];
        for x in strata {
            let start = values.len();
            values.extend_from_slice(x);
            values[start..].sort_unstable_by(f64::total_cmp);
            offsets.push(values.len());
        }
        Ok(SortedStrata { values, offsets })
    }

    fn len(&self) -> usize {
        self.offsets.len() - 1
    }

    fn range(&self, s: usize) -> std::ops::Range<usize> {
        self.offsets[s]..self.offsets[s + 1]
    }

    /// Adds a resample of stratum `s` to `counts`.
    fn draw(&self, s: usize, counts: &mut [usize], rng: &mut ChaCha8Rng) {
        let r = self.range(s);
        let n = r.len();
        let c = &mut counts[r];
        for _ in 0..n {
            c[rng.random_range(0..n)] += 1;
        }
    }
}

/// `(1/S) Σ_s 2U_s / (2 n_s m_s)` for the multisets given by the counts.
fn mean_pair_score(xs: &SortedStrata, cx: &[usize], ys: &SortedStrata, cy: &[usize]) -> f64 {
    let mut total = 0.0;
    for s in 0..xs.len() {
        let (rx, ry) = (xs.range(s), ys.range(s));
        let (n, m) = (rx.len() as f64, ry.len() as f64);
        let twice_u = twice_mann_whitney_u(&xs.values[rx.clone()], &cx[rx], &ys.values[ry.clone()], &cy[ry]);
        total += twice_u as f64 / (2.0 * n * m);
    }
    total / xs.len() as f64
}

/// `2U = Σ_i Σ_j cx_i cy_j (2 [x_i > y_j] + [x_i = y_j])` for ascending `x`
/// and `y`, by a merge: `less` = weight of the `y` below `x_i`, `le` = weight
/// of the `y` at or below it, so each `x_i` adds `cx_i (less + le)`.
fn twice_mann_whitney_u(x: &[f64], cx: &[usize], y: &[f64], cy: &[usize]) -> u128 {
    let (mut lt, mut le) = (0usize, 0usize);
    let (mut less, mut less_eq) = (0u128, 0u128);
    let mut twice = 0u128;
    for (&v, &c) in x.iter().zip(cx) {
        if c == 0 {
            continue;
        }
        while lt < y.len() && y[lt] < v {
            less += cy[lt] as u128;
            lt += 1;
        }
        while le < y.len() && y[le] <= v {
            less_eq += cy[le] as u128;
            le += 1;
        }
        twice += c as u128 * (less + less_eq);
    }
    twice
}

#[cfg(test)]
mod tests {
    use super::*;

    const EPS: f64 = 1e-12;

    fn close(a: f64, b: f64) -> bool {
        (a - b).abs() <= EPS * (1.0 + a.abs().max(b.abs()))
    }

    /// A deterministic pseudo-random sample (no dependence on the code under test).
    fn sample(n: usize, seed: u64, scale: f64) -> Vec<f64> {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        (0..n)
            .map(|_| scale * (rng.random::<f64>() - 0.3).powi(3))
            .collect()
    }

    #[test]
    fn iqm_known_values() {
        // 0..=9: k = 2, mean of 2..=7 = 4.5.
        let x: Vec<f64> = (0..10).map(f64::from).collect();
        assert_eq!(iqm(&x).unwrap(), 4.5);
        // Unsorted, with an outlier trimmed: n = 8, k = 2, mean of 3, 4, 5, 6.
        assert_eq!(iqm(&[100.0, 3.0, -50.0, 4.0, 6.0, 5.0, 2.0, 7.0]).unwrap(), 4.5);
        // n = 5: k = 1, mean of the middle three of 1, 2, 3, 4, 1000.
        assert_eq!(iqm(&[1000.0, 1.0, 2.0, 3.0, 4.0]).unwrap(), 3.0);
        // n ≤ 3: the mean.
        assert_eq!(iqm(&[1.0, 2.0, 6.0]).unwrap(), 3.0);
        assert_eq!(iqm(&[7.5]).unwrap(), 7.5);
    }

    #[test]
    fn mean_and_median_known_values() {
        assert_eq!(Statistic::Mean.of(&[1.0, 2.0, 6.0]).unwrap(), 3.0);
        assert_eq!(Statistic::Median.of(&[5.0, 1.0, 2.0]).unwrap(), 2.0);
        assert_eq!(Statistic::Median.of(&[5.0, 1.0, 2.0, 10.0]).unwrap(), 3.5);
        assert_eq!(Statistic::Median.of(&[4.0]).unwrap(), 4.0);
    }

    #[test]
    fn statistic_names_round_trip() {
        for s in Statistic::ALL {
            assert_eq!(Statistic::from_name(s.name()).unwrap(), s);
            assert_eq!(serde_json::to_string(&s).unwrap(), format!("\"{}\"", s.name()));
        }
        let e = Statistic::from_name("IQM").unwrap_err();
        assert!(e.to_string().contains("statistic = \"IQM\""), "{e}");
        assert!(e.to_string().contains("\"iqm\""), "{e}");
    }

    #[test]
    fn weighted_statistic_matches_expanded_multiset() {
        let sorted = [1.0, 2.0, 3.0, 10.0];
        let counts = [0, 3, 1, 2]; // 2, 2, 2, 3, 10, 10
        assert!(close(
            weighted_statistic(Statistic::Mean, &sorted, &counts, 6),
            29.0 / 6.0
        ));
        assert_eq!(weighted_statistic(Statistic::Median, &sorted, &counts, 6), 2.5);
        // k = 1: 2, 2, 3, 10.
        assert_eq!(weighted_statistic(Statistic::Iqm, &sorted, &counts, 6), 4.25);
    }

    #[test]
    fn percentile_matches_numpy_linear() {
        let v = [1.0, 2.0, 4.0, 8.0];
        assert_eq!(percentile_sorted(&v, 0.0), 1.0);
        assert_eq!(percentile_sorted(&v, 1.0), 8.0);
        assert_eq!(percentile_sorted(&v, 0.5), 3.0); // h = 1.5
        assert!(close(percentile_sorted(&v, 0.25), 1.75)); // h = 0.75
        assert_eq!(percentile_sorted(&[3.0], 0.025), 3.0);
    }

    #[test]
    fn bootstrap_point_is_pooled_statistic_and_ci_contains_it() {
        let a = sample(20, 1, 10.0);
        let b = sample(30, 2, 10.0);
        let pooled: Vec<f64> = a.iter().chain(&b).copied().collect();
        for stat in Statistic::ALL {
            let ci = stratified_bootstrap(&[&a, &b], stat, 2000, 0.95, 7).unwrap();
            assert!(close(ci.point, stat.of(&pooled).unwrap()), "{stat:?}");
            assert!(ci.lo <= ci.point && ci.point <= ci.hi, "{stat:?} {ci:?}");
            assert!(ci.lo < ci.hi, "{stat:?} {ci:?}");
        }
    }

    #[test]
    fn bootstrap_ci_narrows_with_more_data() {
        let small = sample(10, 3, 1.0);
        let large: Vec<f64> = (0..16).flat_map(|_| small.iter().copied()).collect();
        for stat in Statistic::ALL {
            let w_small = {
                let ci = stratified_bootstrap(&[&small], stat, 2000, 0.95, 0).unwrap();
                ci.hi - ci.lo
            };
            let w_large = {
                let ci = stratified_bootstrap(&[&large], stat, 2000, 0.95, 0).unwrap();
                ci.hi - ci.lo
            };
            // Width scales as 1/sqrt(n): 16x the data, about a quarter the width.
            assert!(w_large < 0.5 * w_small, "{stat:?}: {w_large} vs {w_small}");
        }
        // And a higher confidence gives a wider interval on the same draws.
        let ci90 = stratified_bootstrap(&[&small], Statistic::Mean, 2000, 0.9, 0).unwrap();
        let ci99 = stratified_bootstrap(&[&small], Statistic::Mean, 2000, 0.99, 0).unwrap();
        assert!(ci99.lo < ci90.lo && ci90.hi < ci99.hi);
    }

    #[test]
    fn bootstrap_is_deterministic_and_seed_dependent() {
        let a = sample(15, 4, 3.0);
        let b = sample(15, 5, 3.0);
        let r1 = stratified_bootstrap(&[&a, &b], Statistic::Iqm, 500, 0.95, 42).unwrap();
        let r2 = stratified_bootstrap(&[&a, &b], Statistic::Iqm, 500, 0.95, 42).unwrap();
        assert_eq!(r1, r2);
        let r3 = stratified_bootstrap(&[&a, &b], Statistic::Iqm, 500, 0.95, 43).unwrap();
        assert_eq!(r1.point, r3.point);
        assert!(r1.lo != r3.lo || r1.hi != r3.hi);
        // The order of the values within a stratum does not matter.
        let mut a_rev = a.clone();
        a_rev.reverse();
        let r4 = stratified_bootstrap(&[&a_rev, &b], Statistic::Iqm, 500, 0.95, 42).unwrap();
        assert_eq!(r1, r4);
    }

    #[test]
    fn bootstrap_is_stratified() {
        // Two strata of constant values: each resample keeps 5 of each, so the
        // statistic never moves.
        let (a, b) = ([0.0; 5], [1.0; 5]);
        let ci = stratified_bootstrap(&[&a, &b], Statistic::Mean, 1000, 0.95, 1).unwrap();
        assert_eq!((ci.point, ci.lo, ci.hi), (0.5, 0.5, 0.5));
        // Pooled into one stratum, it does.
        let ab = [0.0, 0.0, 0.0, 0.0, 0.0, 1.0, 1.0, 1.0, 1.0, 1.0];
        let ci = stratified_bootstrap(&[&ab], Statistic::Mean, 1000, 0.95, 1).unwrap();
        assert!(ci.lo < 0.4 && ci.hi > 0.6, "{ci:?}");
    }

    #[test]
    fn probability_of_improvement_hand_worked() {
        let p = |x: &[&[f64]], y: &[&[f64]]| probability_of_improvement(x, y, 10, 0.95, 0).unwrap().point;
        // x = {1, 3}, y = {2}: pairs (1,2) loss, (3,2) win → 1/2.
        assert_eq!(p(&[&[1.0, 3.0]], &[&[2.0]]), 0.5);
        // x = {2, 2}, y = {1, 2, 3}: per x: 1 win, 1 tie, 1 loss → 1.5/3 = 0.5.
        assert_eq!(p(&[&[2.0, 2.0]], &[&[1.0, 2.0, 3.0]]), 0.5);
        // x = {3, 4}, y = {1, 3, 5}: 3: 1 win + ½ tie; 4: 2 wins → 3.5/6.
        assert!(close(p(&[&[4.0, 3.0]], &[&[5.0, 1.0, 3.0]]), 3.5 / 6.0));
        // All ties → ½; X always better → 1; always worse → 0.
        assert_eq!(p(&[&[1.0, 1.0]], &[&[1.0]]), 0.5);
        assert_eq!(p(&[&[5.0, 6.0]], &[&[1.0, 2.0]]), 1.0);
        assert_eq!(p(&[&[0.0]], &[&[1.0, 2.0]]), 0.0);
        // Mean over strata, not over pooled pairs: (1 + 0 + 0.5) / 3.
        let x: [&[f64]; 3] = [&[5.0], &[0.0, 0.0, 0.0], &[1.0, 3.0]];
        let y: [&[f64]; 3] = [&[1.0, 2.0, 3.0], &[1.0], &[2.0]];
        assert!(close(p(&x, &y), 0.5));
    }

    #[test]
    fn probability_of_improvement_matches_brute_force_and_ci() {
        let x: Vec<Vec<f64>> = (0..4).map(|s| sample(8 + s, 10 + s as u64, 2.0)).collect();
        let y: Vec<Vec<f64>> = (0..4).map(|s| sample(12 - s, 20 + s as u64, 1.5)).collect();
        let mut brute = 0.0;
        for (xs, ys) in x.iter().zip(&y) {
            let mut u = 0.0;
            for &a in xs {
                for &b in ys {
                    u += if a > b {
                        1.0
                    } else if a == b {
                        0.5
                    } else {
                        0.0
                    };
                }
            }
            brute += u / (xs.len() * ys.len()) as f64;
        }
        brute /= 4.0;
        let xr: Vec<&[f64]> = x.iter().map(|v| v.as_slice()).collect();
        let yr: Vec<&[f64]> = y.iter().map(|v| v.as_slice()).collect();
        let ci = probability_of_improvement(&xr, &yr, 2000, 0.95, 3).unwrap();
        assert!(close(ci.point, brute), "{} vs {brute}", ci.point);
        assert!(
            0.0 <= ci.lo && ci.lo <= ci.point && ci.point <= ci.hi && ci.hi <= 1.0,
            "{ci:?}"
        );
        assert!(ci.lo < ci.hi);
        assert_eq!(ci, probability_of_improvement(&xr, &yr, 2000, 0.95, 3).unwrap());
        let other = probability_of_improvement(&xr, &yr, 2000, 0.95, 4).unwrap();
        assert!(other.lo != ci.lo || other.hi != ci.hi);
        // Swapping the controllers mirrors the estimate: P(Y > X) = 1 − P(X > Y).
        let swapped = probability_of_improvement(&yr, &xr, 10, 0.95, 3).unwrap();
        assert!(close(swapped.point, 1.0 - ci.point));
    }

    #[test]
    fn normalized_score_values() {
        assert_eq!(normalized_score(5.0, 0.0, 10.0).unwrap(), 50.0);
        assert_eq!(normalized_score(0.0, 0.0, 10.0).unwrap(), 0.0);
        assert_eq!(normalized_score(10.0, 0.0, 10.0).unwrap(), 100.0);
        assert_eq!(normalized_score(-5.0, 0.0, 10.0).unwrap(), -50.0);
        // Lower is better: high < low.
        assert_eq!(normalized_score(2.0, 10.0, 2.0).unwrap(), 100.0);
        assert_eq!(
            normalized_scores(&[1.0, 3.0], 1.0, 3.0).unwrap(),
            vec![0.0, 100.0]
        );
    }

    fn message(r: Result<impl std::fmt::Debug, StatsError>) -> String {
        r.unwrap_err().to_string()
    }

    #[test]
    fn errors_name_the_argument_and_value() {
        let ok = [1.0, 2.0];
        assert_eq!(message(iqm(&[])), "x is empty; at least one value is needed");
        assert_eq!(
            message(iqm(&[1.0, f64::NAN])),
            "x[1] = NaN is not finite; allowed: finite values"
        );
        let m = message(stratified_bootstrap(&[&ok], Statistic::Mean, 0, 0.95, 0));
        assert_eq!(m, "reps = 0 is outside the allowed range 1..=1000000");
        let m = message(stratified_bootstrap(
            &[&ok],
            Statistic::Mean,
            MAX_REPS + 1,
            0.95,
            0,
        ));
        assert!(m.starts_with("reps = 1000001 "), "{m}");
        for c in [0.0, 1.0, -0.5, 1.5, f64::NAN] {
            let m = message(stratified_bootstrap(&[&ok], Statistic::Mean, 10, c, 0));
            assert!(
                m.starts_with(&format!("confidence = {c} ")) && m.contains("(0, 1)"),
                "{m}"
            );
        }
        let m = message(stratified_bootstrap(&[], Statistic::Mean, 10, 0.95, 0));
        assert_eq!(m, "strata is empty; at least one stratum is needed");
        let m = message(stratified_bootstrap(&[&ok, &[]], Statistic::Mean, 10, 0.95, 0));
        assert_eq!(m, "strata[1] is empty; at least one value is needed");
        let m = message(stratified_bootstrap(
            &[&ok, &[0.0, f64::INFINITY]],
            Statistic::Iqm,
            10,
            0.95,
            0,
        ));
        assert_eq!(m, "strata[1][1] = inf is not finite; allowed: finite values");
        let m = message(probability_of_improvement(&[&ok, &ok], &[&ok], 10, 0.95, 0));
        assert!(m.starts_with("x_strata has 2 strata and y_strata has 1"), "{m}");
        let m = message(probability_of_improvement(&[&ok], &[&[f64::NAN]], 10, 0.95, 0));
        assert!(m.starts_with("y_strata[0][0] = NaN"), "{m}");
        let m = message(probability_of_improvement(&[&[]], &[&ok], 10, 0.95, 0));
        assert!(m.starts_with("x_strata[0] is empty"), "{m}");
        let m = message(probability_of_improvement(&[&ok], &[&ok], 0, 0.95, 0));
        assert!(m.starts_with("reps = 0"), "{m}");
        let m = message(normalized_score(1.0, 2.0, 2.0));
        assert!(m.starts_with("high = 2 ") && m.contains("low = 2"), "{m}");
        assert!(message(normalized_score(f64::NAN, 0.0, 1.0)).starts_with("x = NaN "));
        assert!(message(normalized_score(1.0, f64::NEG_INFINITY, 1.0)).starts_with("low = -inf "));
        assert!(message(normalized_score(1.0, 0.0, f64::INFINITY)).starts_with("high = inf "));
        assert!(message(normalized_scores(&[0.0, f64::NAN], 0.0, 1.0)).starts_with("x[1] = NaN "));
        assert!(message(normalized_score(1.0, -f64::MAX, f64::MAX)).contains("overflows"));
    }

    #[test]
    fn huge_values_do_not_overflow_the_mean() {
        let x = [f64::MAX, f64::MAX, f64::MAX / 2.0];
        let m = Statistic::Mean.of(&x).unwrap();
        assert!(m.is_finite() && m > 0.8 * f64::MAX);
        let ci = stratified_bootstrap(&[&x], Statistic::Median, 100, 0.95, 0).unwrap();
        assert!(ci.lo.is_finite() && ci.hi.is_finite());
        let ci = stratified_bootstrap(&[&[-f64::MAX, f64::MAX]], Statistic::Mean, 100, 0.5, 0).unwrap();
        assert!(ci.lo.is_finite() && ci.hi.is_finite() && ci.lo <= ci.hi, "{ci:?}");
    }

    #[test]
    fn two_thousand_reps_over_fifty_values_is_fast() {
        let strata: Vec<Vec<f64>> = (0..5).map(|s| sample(10, s, 100.0)).collect();
        let refs: Vec<&[f64]> = strata.iter().map(|v| v.as_slice()).collect();
        let start = std::time::Instant::now();
        for stat in Statistic::ALL {
            stratified_bootstrap(&refs, stat, 2000, 0.95, 0).unwrap();
        }
        probability_of_improvement(&refs, &refs, 2000, 0.95, 0).unwrap();
        // Four runs; generous for an unoptimized build on a busy machine.
        let elapsed = start.elapsed();
        assert!(elapsed.as_millis() < 400, "{elapsed:?}");
    }
}
