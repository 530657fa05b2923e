//! Static shards of a sweep for job arrays: `--task K --of N` runs only the
//! runs of shard `K` (0-based), balanced by estimated cost.
//!
//! The runs of the whole plan (finished or not, so a shard always holds the
//! same runs) are taken longest first and each given to the shard with the
//! least estimated work so far (the lowest `K` on ties): every shard gets
//! within one run of the same work. Without `--task`/`--of`, Slurm's
//! `SLURM_ARRAY_TASK_ID`, `SLURM_ARRAY_TASK_MIN`, `SLURM_ARRAY_TASK_STEP`
//! and `SLURM_ARRAY_TASK_COUNT` give them (`K = (ID - MIN) / STEP`, so
//! `--array=1-8` and `--array=0-14:2` both give `K = 0..7`). Other
//! schedulers: pass them explicitly (PBS Pro: `--task $PBS_ARRAY_INDEX`,
//! Torque: `$PBS_ARRAYID`, LSF: `$((LSB_JOBINDEX - 1))`, with `--of` the
//! size of the array).
//!
//! Shards only choose which runs a worker tries: the claims still decide
//! who runs them, so shards, unsharded workers and MPI ranks can share one
//! directory.

/// Shard `task` of `of`.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Shard {
    pub task: usize,
    pub of: usize,
}

/// Why a shard could not be made.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum ShardError {
    #[error("--task {task} --of {of}: the task must be in 0..{of} (0-based)")]
    OutOfRange { task: usize, of: usize },
    #[error("--of must be at least 1")]
    NoShards,
    #[error("--task and --of go together: give both (or neither, inside a Slurm job array)")]
    Half,
    #[error("{variable} = `{value}` is not a whole number")]
    Environment { variable: String, value: String },
}

impl Shard {
    pub fn new(task: usize, of: usize) -> Result<Self, ShardError> {
        if of == 0 {
            return Err(ShardError::NoShards);
        }
        if task >= of {
            return Err(ShardError::OutOfRange { task, of });
        }
        Ok(Shard { task, of })
    }

    /// From the command line, else from Slurm's job-array variables (read
    /// through `var`), else none.
    pub fn resolve(
        task: Option<usize>,
        of: Option<usize>,
        var: impl Fn(&str) -> Option<String>,
    ) -> Result<Option<(Self, &'static str)>, ShardError> {
        match (task, of) {
            (Some(t), Some(n)) => return Ok(Some((Shard::new(t, n)?, "--task/--of"))),
            (None, None) => {}
            _ => return Err(ShardError::Half),
        }
        let number = |name: &str| -> Result<Option<usize>, ShardError> {
            match var(name) {
                None => Ok(None),
                Some(v) => v
                    .trim()
                    .parse()
                    .map(Some)
                    .map_err(|_| ShardError::Environment {
                        variable: name.into(),
                        value: v,
                    }),
            }
        };
        let (Some(id), Some(count)) = (
            number("SLURM_ARRAY_TASK_ID")?,
            number("SLURM_ARRAY_TASK_COUNT")?,
        ) else {
            return Ok(None);
        };
        let min = number("SLURM_ARRAY_TASK_MIN")?.unwrap_or(0);
        let step = number("SLURM_ARRAY_TASK_STEP")?.unwrap_or(1).max(1);
        let task = id.saturating_sub(min) / step;
        Ok(Some((Shard::new(task, count)?, "SLURM_ARRAY_TASK_*")))
    }
}

/// The shard of each run, from the runs' estimated costs.
pub fn assign(costs: &[f64], shards: usize) -> Vec<usize> {
    let mut order: Vec<usize> = (0..costs.len()).collect();
    order.sort_by(|&a, &b| costs[b].total_cmp(&costs[a]).then(a.cmp(&b)));
    let mut load = vec![0.0f64; shards.max(1)];
    let mut of = vec![0; costs.len()];
    for i in order {
        let k = (0..load.len())
            .min_by(|&a, &b| load[a].total_cmp(&load[b]).then(a.cmp(&b)))
            .expect("one shard");
        load[k] += costs[i];
        of[i] = k;
    }
    of
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn shards_are_balanced_and_cover_every_run_once() {
        let costs: Vec<f64> = (0..50).map(|k| 1.0 + (k % 7) as f64 * 3.0).collect();
        let of = assign(&costs, 4);
        let mut load = [0.0; 4];
        for (i, &k) in of.iter().enumerate() {
            load[k] += costs[i];
        }
        let (lo, hi) = (
            load.iter().cloned().fold(f64::INFINITY, f64::min),
            load.iter().cloned().fold(0.0, f64::max),
        );
        // Longest first to the least loaded: the spread is at most one run.
        let largest = costs.iter().cloned().fold(0.0, f64::max);
        assert!(hi - lo <= largest, "{load:?}");
        assert_eq!(assign(&costs, 1), vec![0; 50]);
    }

    #[test]
    fn slurm_variables_give_the_shard() {
        let env = |pairs: &'static [(&'static str, &'static str)]| {
            move |k: &str| {
                pairs
                    .iter()
                    .find(|(n, _)| *n == k)
                    .map(|(_, v)| v.to_string())
            }
        };
        let slurm = env(&[
            ("SLURM_ARRAY_TASK_ID", "5"),
            ("SLURM_ARRAY_TASK_MIN", "1"),
            ("SLURM_ARRAY_TASK_COUNT", "8"),
        ]);
        assert_eq!(
            Shard::resolve(None, None, slurm).unwrap().unwrap().0,
            Shard { task: 4, of: 8 }
        );
        let stepped = env(&[
            ("SLURM_ARRAY_TASK_ID", "14"),
            ("SLURM_ARRAY_TASK_MIN", "0"),
            ("SLURM_ARRAY_TASK_STEP", "2"),
            ("SLURM_ARRAY_TASK_COUNT", "8"),
        ]);
        assert_eq!(
            Shard::resolve(None, None, stepped).unwrap().unwrap().0,
            Shard { task: 7, of: 8 }
        );
        // The command line wins; none at all is no shard.
        assert_eq!(
            Shard::resolve(Some(0), Some(2), slurm).unwrap().unwrap().0,
            Shard { task: 0, of: 2 }
        );
        assert_eq!(Shard::resolve(None, None, |_| None).unwrap(), None);
        assert_eq!(
            Shard::resolve(Some(2), Some(2), |_| None).unwrap_err(),
            ShardError::OutOfRange { task: 2, of: 2 }
        );
        assert_eq!(
            Shard::resolve(Some(1), None, |_| None).unwrap_err(),
            ShardError::Half
        );
        let bad = env(&[
            ("SLURM_ARRAY_TASK_ID", "x"),
            ("SLURM_ARRAY_TASK_COUNT", "2"),
        ]);
        assert!(matches!(
            Shard::resolve(None, None, bad).unwrap_err(),
            ShardError::Environment { .. }
        ));
    }
}
