//! Evaluating many input vectors at once, in parallel.

use rayon::prelude::*;

use super::error::FuzzyError;
use super::system::FuzzySystem;

/// Rows per parallel task: large enough that the scratch buffer's one
/// allocation per task is negligible.
const ROWS_PER_TASK: usize = 256;

impl FuzzySystem {
    /// Evaluates each row of `inputs` (row-major, `num_inputs()` columns) into
    /// the matching row of `outputs` (`num_outputs()` columns), and sets
    /// `no_rule_fired[i]` to the bit mask of the outputs of row `i` that fell
    /// back to the midpoint. Rows are evaluated in parallel (rayon); results
    /// do not depend on the thread count. The first row that fails (a NaN
    /// input) is reported with its index.
    pub fn evaluate_batch(
        &self,
        inputs: &[f64],
        outputs: &mut [f64],
        no_rule_fired: &mut [u64],
    ) -> Result<(), (usize, FuzzyError)> {
        let (ni, no) = (self.num_inputs(), self.num_outputs());
        let rows = no_rule_fired.len();
        if inputs.len() != rows * ni {
            return Err((
                0,
                FuzzyError::InputCount {
                    expected: rows * ni,
                    got: inputs.len(),
                },
            ));
        }
        if outputs.len() != rows * no {
            return Err((
                0,
                FuzzyError::OutputCount {
                    expected: rows * no,
                    got: outputs.len(),
                },
            ));
        }
        outputs
            .par_chunks_mut(ROWS_PER_TASK * no)
            .zip(no_rule_fired.par_chunks_mut(ROWS_PER_TASK))
            .enumerate()
            .try_for_each(|(task, (out, flags))| {
                let mut scratch = self.scratch();
                let first = task * ROWS_PER_TASK;
                for (j, (row_out, flag)) in out.chunks_mut(no).zip(flags.iter_mut()).enumerate() {
                    let row = first + j;
                    let x = &inputs[row * ni..(row + 1) * ni];
                    let f = self
                        .evaluate_into(x, &mut scratch, row_out)
                        .map_err(|e| (row, e))?;
                    *flag = f.no_rule_fired_mask();
                }
                Ok(())
            })
    }
}

#[cfg(test)]
mod tests {
    use crate::fuzzy::{thesis_force_controller, thesis_gear_shifter};

    #[test]
    fn batch_matches_single_evaluations() {
        let fis = thesis_force_controller();
        let inputs: Vec<f64> = (0..2000)
            .flat_map(|i| [f64::from(i % 300) - 150.0, f64::from(i % 21) - 10.0])
            .collect();
        let mut out = vec![0.0; 1000];
        let mut flags = vec![0; 1000];
        fis.evaluate_batch(&inputs[..2000], &mut out, &mut flags).unwrap();
        for (i, row) in inputs[..2000].chunks(2).enumerate() {
            assert_eq!(out[i], fis.evaluate(row).unwrap().outputs[0]);
        }
    }

    #[test]
    fn batch_reports_the_failing_row_and_bad_shapes() {
        let fis = thesis_gear_shifter();
        let mut out = vec![0.0; 3];
        let mut flags = vec![0; 3];
        let (row, _) = fis
            .evaluate_batch(&[0.0, f64::NAN, 1.0], &mut out, &mut flags)
            .unwrap_err();
        assert_eq!(row, 1);
        assert!(fis.evaluate_batch(&[0.0, 1.0], &mut out, &mut flags).is_err());
    }
}
