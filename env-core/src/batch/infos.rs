//! Every env's last info, column by column: Gymnasium's vector layout of
//! `infos`, kept by the batch and written by the threads that step the envs.

use rayon::prelude::*;

use crate::env::{EndReason, StepInfo};

const FLOATS: usize = StepInfo::FLOAT_KEYS.len();
const INTS: usize = StepInfo::INT_KEYS.len();

/// Infos of many envs column by column, Gymnasium's vector layout: one
/// array per key of [`StepInfo::FLOAT_KEYS`] and [`StepInfo::INT_KEYS`] over
/// the envs (0 where an env has no info), and the envs whose episode ended.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct InfoColumns {
    /// `floats[k][i]`: float entry `k` of env `i`.
    pub floats: Vec<Vec<f64>>,
    /// `ints[k][i]`: integer entry `k` of env `i`.
    pub ints: Vec<Vec<i64>>,
    /// `(i, why)` for each env `i` whose episode ended, in env order.
    pub end_reasons: Vec<(usize, EndReason)>,
}

/// The infos of `n` envs, one column per key. Columns start a cache line more
/// than a multiple of 64 values apart, so that the entries of one env fall in
/// different L1 cache sets: with columns a whole number of pages apart,
/// writing one env's 19 entries evicted the lines of the others, and writing
/// a batch's infos took four times as long.
#[derive(Clone, Debug)]
pub(crate) struct InfoTable {
    n: usize,
    stride: usize,
    floats: Vec<f64>,
    ints: Vec<i64>,
    end_reasons: Vec<Option<EndReason>>,
}

impl InfoTable {
    /// The table of `n` envs without infos (zeros).
    pub(crate) fn new(n: usize) -> Self {
        Self::try_new(n).expect("an info table the allocator refused")
    }

    /// [`InfoTable::new`], with an allocation failure as an error.
    pub(crate) fn try_new(n: usize) -> Result<Self, crate::check::SizeError> {
        use crate::check::try_vec;
        let stride = n.next_multiple_of(64) + 8;
        Ok(InfoTable {
            n,
            stride,
            floats: try_vec("the batch's info table", FLOATS * stride, 0.0)?,
            ints: try_vec("the batch's info table", INTS * stride, 0)?,
            end_reasons: try_vec("the batch's info table", n, None)?,
        })
    }

    /// Every row, to write into.
    pub(crate) fn rows(&mut self) -> InfoRows<'_> {
        let n = self.n;
        let mut floats = self.floats.chunks_exact_mut(self.stride);
        let mut ints = self.ints.chunks_exact_mut(self.stride);
        InfoRows {
            floats: std::array::from_fn(|_| floats.next().map(|c| &mut c[..n]).unwrap_or_default()),
            ints: std::array::from_fn(|_| ints.next().map(|c| &mut c[..n]).unwrap_or_default()),
            end_reasons: &mut self.end_reasons,
        }
    }

    /// The columns as new vectors, copied by the threads of the current
    /// rayon pool when the table is large (waking a second thread costs
    /// more than it saves below about 256 KiB: measured 7 % slower at 1024
    /// envs, 5 % faster at 4096).
    pub(crate) fn columns(&self) -> InfoColumns {
        const PARALLEL_FROM_BYTES: usize = 256 << 10;
        let n = self.n;
        let copy_f = |c: &[f64]| c[..n].to_vec();
        let copy_i = |c: &[i64]| c[..n].to_vec();
        let (floats, ints) = if n * (FLOATS + INTS) * 8 >= PARALLEL_FROM_BYTES {
            rayon::join(
                || self.floats.par_chunks_exact(self.stride).map(copy_f).collect(),
                || self.ints.par_chunks_exact(self.stride).map(copy_i).collect(),
            )
        } else {
            (
                self.floats.chunks_exact(self.stride).map(copy_f).collect(),
                self.ints.chunks_exact(self.stride).map(copy_i).collect(),
            )
        };
        let end_reasons = self
            .end_reasons
            .iter()
            .enumerate()
            .filter_map(|(i, r)| r.map(|r| (i, r)))
            .collect();
        InfoColumns {
            floats,
            ints,
            end_reasons,
        }
    }
}

/// The same rows of every column of an [`InfoTable`].
pub(crate) struct InfoRows<'a> {
    floats: [&'a mut [f64]; FLOATS],
    ints: [&'a mut [i64]; INTS],
    end_reasons: &'a mut [Option<EndReason>],
}

impl<'a> InfoRows<'a> {
    /// Consecutive windows of `len` rows (the last one shorter), one per
    /// chunk of envs stepped in parallel.
    pub(crate) fn split(self, len: usize) -> Vec<InfoRows<'a>> {
        let mut floats = self.floats.map(|c| c.chunks_mut(len));
        let mut ints = self.ints.map(|c| c.chunks_mut(len));
        self.end_reasons
            .chunks_mut(len)
            .map(|end_reasons| InfoRows {
                floats: floats.each_mut().map(|c| c.next().unwrap_or_default()),
                ints: ints.each_mut().map(|c| c.next().unwrap_or_default()),
                end_reasons,
            })
            .collect()
    }

    /// Sets row `row` to `info` (zeros and no end reason for `None`).
    #[inline]
    pub(crate) fn set(&mut self, row: usize, info: Option<&StepInfo>) {
        let (floats, ints, end_reason) = match info {
            Some(info) => (info.float_values(), info.int_values(), info.end_reason),
            None => ([0.0; FLOATS], [0; INTS], None),
        };
        for (column, value) in self.floats.iter_mut().zip(floats) {
            column[row] = value;
        }
        for (column, value) in self.ints.iter_mut().zip(ints) {
            column[row] = value;
        }
        self.end_reasons[row] = end_reason;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn info(i: usize) -> StepInfo {
        StepInfo {
            speed_mps: i as f64,
            gear: i % 7,
            end_reason: (i % 3 == 0).then_some(EndReason::Stalled),
            ..StepInfo::default()
        }
    }

    #[test]
    fn rows_written_in_windows_come_out_as_columns() {
        // Copied out by one thread, and (large enough) by two.
        for n in [37, 2000] {
            check_columns(n);
        }
    }

    fn check_columns(n: usize) {
        let mut table = InfoTable::new(n);
        for (w, mut window) in table.rows().split(8).into_iter().enumerate() {
            for row in 0..8.min(n - 8 * w) {
                let i = 8 * w + row;
                window.set(row, (i != 5).then(|| info(i)).as_ref());
            }
        }
        let cols = rayon::ThreadPoolBuilder::new()
            .num_threads(2)
            .build()
            .unwrap()
            .install(|| table.columns());
        let speed = StepInfo::FLOAT_KEYS
            .iter()
            .position(|&k| k == "speed_mps")
            .unwrap();
        let gear = StepInfo::INT_KEYS.iter().position(|&k| k == "gear").unwrap();
        for i in 0..n {
            let expected = if i == 5 { StepInfo::default() } else { info(i) };
            let floats: Vec<f64> = cols.floats.iter().map(|c| c[i]).collect();
            let ints: Vec<i64> = cols.ints.iter().map(|c| c[i]).collect();
            assert_eq!(floats, expected.float_values());
            assert_eq!(ints, expected.int_values());
            assert_eq!(cols.floats[speed][i], expected.speed_mps);
            assert_eq!(cols.ints[gear][i], expected.gear as i64);
        }
        let ended: Vec<usize> = (0..n).filter(|i| i % 3 == 0).collect();
        assert_eq!(
            cols.end_reasons,
            ended.iter().map(|&i| (i, EndReason::Stalled)).collect::<Vec<_>>()
        );
    }
}
