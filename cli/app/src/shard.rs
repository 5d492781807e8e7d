//! `--shard I/N | auto | auto/N`: which shard of every shardable node a process computes
//! (issue 12), given by hand or taken from the cluster scheduler that started the process.
//!
//! - A Slurm job array (`sbatch --array=A-B[:S]`) sets, in each task, SLURM_ARRAY_TASK_ID (its
//!   own index), SLURM_ARRAY_TASK_MIN / _MAX (the lowest and highest index),
//!   SLURM_ARRAY_TASK_STEP (the step S) and SLURM_ARRAY_TASK_COUNT (the number of tasks)
//!   (Slurm's `sbatch` manual, "OUTPUT ENVIRONMENT VARIABLES", and its job-array guide). The
//!   shard is the task's rank in the array, `(ID − MIN) / STEP`, of COUNT shards, so an array
//!   may start at 1 (`--array=1-3`) or step (`--array=0-15:4`). An index list that is not
//!   one range (`--array=1,2,9`) has ranks that are not `(ID − MIN) / STEP`: it is refused
//!   with an out-of-range or off-step error rather than computing a wrong shard.
//! - A Kubernetes Indexed Job (`completionMode: Indexed`) sets JOB_COMPLETION_INDEX in each
//!   pod, 0 to completions − 1; the pod is not told the count, so it is given as `auto/N`.

use specgraph_core::Shard;

/// Why a `--shard` spec (or the scheduler's environment behind `auto`) gives no shard.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum ShardError {
    #[error("--shard {spec}: expected I/N (e.g. 0/3), `auto` or `auto/N`")]
    Syntax { spec: String },
    #[error("--shard {spec}: {what} `{value}` is not a whole number ≥ 0")]
    NotANumber {
        spec: String,
        what: &'static str,
        value: String,
    },
    #[error("--shard {spec}: SLURM_ARRAY_TASK_COUNT is not set")]
    NoSlurmCount { spec: String },
    #[error("--shard {spec}: the Slurm array has {tasks} tasks, not {count}")]
    SlurmCount {
        spec: String,
        tasks: usize,
        count: usize,
    },
    #[error("--shard {spec}: SLURM_ARRAY_TASK_ID {id} is below SLURM_ARRAY_TASK_MIN {min}")]
    BelowMin { spec: String, id: usize, min: usize },
    #[error(
        "--shard {spec}: SLURM_ARRAY_TASK_ID {id} is not SLURM_ARRAY_TASK_MIN {min} plus a \
         multiple of SLURM_ARRAY_TASK_STEP {step} (an array of one range is needed, e.g. \
         --array=0-15:4)"
    )]
    OffStep {
        spec: String,
        id: usize,
        min: usize,
        step: usize,
    },
    #[error(
        "--shard {spec}: a Kubernetes Indexed Job gives the index only; give the count as \
         `--shard auto/N` (N = the Job's completions)"
    )]
    KubernetesCount { spec: String },
    #[error(
        "--shard {spec}: no scheduler index in the environment (SLURM_ARRAY_TASK_ID for a \
         Slurm job array, JOB_COMPLETION_INDEX for a Kubernetes Indexed Job)"
    )]
    NoIndex { spec: String },
    #[error("--shard {spec}: the shard count must be at least 1")]
    ZeroCount { spec: String },
    #[error(
        "--shard {spec}: shard index {index} is out of range; {count} shards are numbered 0 to \
         {last}"
    )]
    OutOfRange {
        spec: String,
        index: usize,
        count: usize,
        last: usize,
    },
}

/// The shard of `spec`: `I/N`, `auto` (a Slurm job array) or `auto/N` (a Kubernetes Indexed
/// Job, or a Slurm array checked against N). `env` reads the environment
/// (`|k| std::env::var(k).ok()`); tests pass a table.
pub fn parse_shard(spec: &str, env: &dyn Fn(&str) -> Option<String>) -> Result<Shard, ShardError> {
    let spec_s = || spec.to_string();
    let num = |what: &'static str, v: &str| -> Result<usize, ShardError> {
        v.trim()
            .parse::<usize>()
            .map_err(|_| ShardError::NotANumber {
                spec: spec_s(),
                what,
                value: v.to_string(),
            })
    };
    let (index, count) = match spec.split_once('/') {
        Some(("auto", n)) => (None, Some(num("the count", n)?)),
        None if spec == "auto" => (None, None),
        Some((i, n)) => (Some(num("the index", i)?), Some(num("the count", n)?)),
        None => return Err(ShardError::Syntax { spec: spec_s() }),
    };
    let (index, count) = match index {
        Some(i) => (i, count.unwrap_or(0)),
        None => from_scheduler(spec, count, env, &num)?,
    };
    if count == 0 {
        return Err(ShardError::ZeroCount { spec: spec_s() });
    }
    if index >= count {
        return Err(ShardError::OutOfRange {
            spec: spec_s(),
            index,
            count,
            last: count - 1,
        });
    }
    Ok(Shard { index, count })
}

/// (index, count) of `auto` / `auto/N`; Slurm is looked at first, since a Slurm task never
/// has JOB_COMPLETION_INDEX while a pod could inherit stray SLURM_* variables only by mistake.
fn from_scheduler(
    spec: &str,
    count: Option<usize>,
    env: &dyn Fn(&str) -> Option<String>,
    num: &dyn Fn(&'static str, &str) -> Result<usize, ShardError>,
) -> Result<(usize, usize), ShardError> {
    let spec_s = || spec.to_string();
    if let Some(id) = env("SLURM_ARRAY_TASK_ID") {
        let id = num("SLURM_ARRAY_TASK_ID", &id)?;
        let min = match env("SLURM_ARRAY_TASK_MIN") {
            Some(m) => num("SLURM_ARRAY_TASK_MIN", &m)?,
            None => 0,
        };
        // Slurm sets a step of 1 for a plain range; 0 never comes from Slurm and would divide
        // by zero, so it is read as no step.
        let step = match env("SLURM_ARRAY_TASK_STEP") {
            Some(s) => num("SLURM_ARRAY_TASK_STEP", &s)?.max(1),
            None => 1,
        };
        let tasks = match env("SLURM_ARRAY_TASK_COUNT") {
            Some(n) => num("SLURM_ARRAY_TASK_COUNT", &n)?,
            None => count.ok_or_else(|| ShardError::NoSlurmCount { spec: spec_s() })?,
        };
        if let Some(c) = count.filter(|&c| c != tasks) {
            return Err(ShardError::SlurmCount {
                spec: spec_s(),
                tasks,
                count: c,
            });
        }
        let offset = id.checked_sub(min).ok_or_else(|| ShardError::BelowMin {
            spec: spec_s(),
            id,
            min,
        })?;
        if offset % step != 0 {
            return Err(ShardError::OffStep {
                spec: spec_s(),
                id,
                min,
                step,
            });
        }
        Ok((offset / step, tasks))
    } else if let Some(i) = env("JOB_COMPLETION_INDEX") {
        let n = count.ok_or_else(|| ShardError::KubernetesCount { spec: spec_s() })?;
        Ok((num("JOB_COMPLETION_INDEX", &i)?, n))
    } else {
        Err(ShardError::NoIndex { spec: spec_s() })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// An environment as (name, value) pairs.
    type Vars<'a> = &'a [(&'a str, &'a str)];

    fn shard(spec: &str, vars: Vars) -> Result<Shard, ShardError> {
        let env = |k: &str| {
            vars.iter()
                .find(|(name, _)| *name == k)
                .map(|(_, v)| v.to_string())
        };
        parse_shard(spec, &env)
    }

    fn ok(index: usize, count: usize) -> Result<Shard, ShardError> {
        Ok(Shard { index, count })
    }

    #[test]
    fn given_by_hand() {
        assert_eq!(shard("0/3", &[]), ok(0, 3));
        assert_eq!(shard("2/3", &[]), ok(2, 3));
        assert_eq!(shard(" 1 / 2 ", &[]), ok(1, 2));
        // By hand, the scheduler's variables are not read.
        assert_eq!(shard("1/2", &[("SLURM_ARRAY_TASK_ID", "7")]), ok(1, 2));
    }

    /// `sbatch --array=1-3`: the example of Slurm's job-array guide (tasks 1, 2, 3, MIN 1,
    /// MAX 3, COUNT 3).
    #[test]
    fn a_slurm_array_from_one() {
        for (id, want) in [("1", 0), ("2", 1), ("3", 2)] {
            let vars = [
                ("SLURM_ARRAY_JOB_ID", "36"),
                ("SLURM_ARRAY_TASK_ID", id),
                ("SLURM_ARRAY_TASK_COUNT", "3"),
                ("SLURM_ARRAY_TASK_MAX", "3"),
                ("SLURM_ARRAY_TASK_MIN", "1"),
                ("SLURM_ARRAY_TASK_STEP", "1"),
            ];
            assert_eq!(shard("auto", &vars), ok(want, 3), "task {id}");
            assert_eq!(shard("auto/3", &vars), ok(want, 3), "task {id}");
        }
    }

    /// `sbatch --array=0-3`, deploy/slurm's form, and an older Slurm that sets only the id and
    /// the count.
    #[test]
    fn a_slurm_array_from_zero() {
        let vars = [
            ("SLURM_ARRAY_TASK_ID", "3"),
            ("SLURM_ARRAY_TASK_COUNT", "4"),
            ("SLURM_ARRAY_TASK_MIN", "0"),
            ("SLURM_ARRAY_TASK_MAX", "3"),
        ];
        assert_eq!(shard("auto", &vars), ok(3, 4));
        let bare = [
            ("SLURM_ARRAY_TASK_ID", "2"),
            ("SLURM_ARRAY_TASK_COUNT", "4"),
        ];
        assert_eq!(shard("auto", &bare), ok(2, 4));
        // Without COUNT, auto/N gives it.
        assert_eq!(shard("auto/4", &[("SLURM_ARRAY_TASK_ID", "2")]), ok(2, 4));
        assert_eq!(
            shard("auto", &[("SLURM_ARRAY_TASK_ID", "2")]),
            Err(ShardError::NoSlurmCount {
                spec: "auto".into()
            })
        );
    }

    /// `sbatch --array=0-15:4` ("equivalent to --array=0,4,8,12", sbatch's manual): ranks 0 to 3.
    #[test]
    fn a_slurm_array_with_a_step() {
        for (id, want) in [("0", 0), ("4", 1), ("8", 2), ("12", 3)] {
            let vars = [
                ("SLURM_ARRAY_TASK_ID", id),
                ("SLURM_ARRAY_TASK_COUNT", "4"),
                ("SLURM_ARRAY_TASK_MIN", "0"),
                ("SLURM_ARRAY_TASK_MAX", "12"),
                ("SLURM_ARRAY_TASK_STEP", "4"),
            ];
            assert_eq!(shard("auto", &vars), ok(want, 4), "task {id}");
        }
        // `--array=4-10:2`: tasks 4, 6, 8, 10.
        let vars = [
            ("SLURM_ARRAY_TASK_ID", "10"),
            ("SLURM_ARRAY_TASK_COUNT", "4"),
            ("SLURM_ARRAY_TASK_MIN", "4"),
            ("SLURM_ARRAY_TASK_STEP", "2"),
        ];
        assert_eq!(shard("auto", &vars), ok(3, 4));
    }

    #[test]
    fn a_slurm_array_that_is_not_one_range_is_refused() {
        // `--array=1,2,9`: Slurm says MIN 1, COUNT 3; task 9 is not rank 8.
        let vars = [
            ("SLURM_ARRAY_TASK_ID", "9"),
            ("SLURM_ARRAY_TASK_COUNT", "3"),
            ("SLURM_ARRAY_TASK_MIN", "1"),
            ("SLURM_ARRAY_TASK_MAX", "9"),
        ];
        let e = shard("auto", &vars).unwrap_err();
        assert_eq!(
            e.to_string(),
            "--shard auto: shard index 8 is out of range; 3 shards are numbered 0 to 2"
        );
        let vars = [
            ("SLURM_ARRAY_TASK_ID", "5"),
            ("SLURM_ARRAY_TASK_COUNT", "4"),
            ("SLURM_ARRAY_TASK_MIN", "0"),
            ("SLURM_ARRAY_TASK_STEP", "4"),
        ];
        assert!(matches!(
            shard("auto", &vars),
            Err(ShardError::OffStep { id: 5, step: 4, .. })
        ));
    }

    #[test]
    fn a_slurm_array_of_another_size_than_asked() {
        let vars = [
            ("SLURM_ARRAY_TASK_ID", "1"),
            ("SLURM_ARRAY_TASK_COUNT", "3"),
        ];
        assert_eq!(
            shard("auto/4", &vars).unwrap_err().to_string(),
            "--shard auto/4: the Slurm array has 3 tasks, not 4"
        );
        let below = [
            ("SLURM_ARRAY_TASK_ID", "0"),
            ("SLURM_ARRAY_TASK_MIN", "1"),
            ("SLURM_ARRAY_TASK_COUNT", "3"),
        ];
        assert_eq!(
            shard("auto", &below).unwrap_err().to_string(),
            "--shard auto: SLURM_ARRAY_TASK_ID 0 is below SLURM_ARRAY_TASK_MIN 1"
        );
    }

    /// An Indexed Job with `completions: 4` (deploy/kubernetes/shards.yaml): JOB_COMPLETION_INDEX
    /// 0 to 3 in its pods.
    #[test]
    fn a_kubernetes_indexed_job() {
        for i in 0..4 {
            let index = i.to_string();
            let vars = [("JOB_COMPLETION_INDEX", index.as_str())];
            assert_eq!(shard("auto/4", &vars), ok(i, 4));
        }
        let vars = [("JOB_COMPLETION_INDEX", "2")];
        let e = shard("auto", &vars).unwrap_err();
        assert_eq!(
            e,
            ShardError::KubernetesCount {
                spec: "auto".into()
            }
        );
        assert!(e.to_string().contains("give the count as `--shard auto/N`"));
        assert_eq!(
            shard("auto/2", &vars).unwrap_err().to_string(),
            "--shard auto/2: shard index 2 is out of range; 2 shards are numbered 0 to 1"
        );
    }

    #[test]
    fn bad_specs_and_values_are_clear_errors() {
        let cases: &[(&str, Vars, &str)] = &[
            (
                "3/3",
                &[],
                "--shard 3/3: shard index 3 is out of range; 3 shards are numbered 0 to 2",
            ),
            (
                "0/0",
                &[],
                "--shard 0/0: the shard count must be at least 1",
            ),
            (
                "auto/0",
                &[("JOB_COMPLETION_INDEX", "0")],
                "the shard count must be at least 1",
            ),
            (
                "x/2",
                &[],
                "--shard x/2: the index `x` is not a whole number ≥ 0",
            ),
            (
                "1/y",
                &[],
                "--shard 1/y: the count `y` is not a whole number ≥ 0",
            ),
            ("-1/2", &[], "the index `-1` is not a whole number ≥ 0"),
            (
                "3",
                &[],
                "--shard 3: expected I/N (e.g. 0/3), `auto` or `auto/N`",
            ),
            ("automatic", &[], "expected I/N"),
            (
                "auto",
                &[],
                "--shard auto: no scheduler index in the environment",
            ),
            ("auto/3", &[], "no scheduler index in the environment"),
            (
                "auto",
                &[
                    ("SLURM_ARRAY_TASK_ID", "one"),
                    ("SLURM_ARRAY_TASK_COUNT", "3"),
                ],
                "--shard auto: SLURM_ARRAY_TASK_ID `one` is not a whole number ≥ 0",
            ),
            (
                "auto",
                &[("SLURM_ARRAY_TASK_ID", "1"), ("SLURM_ARRAY_TASK_COUNT", "")],
                "SLURM_ARRAY_TASK_COUNT `` is not a whole number ≥ 0",
            ),
            (
                "auto/3",
                &[("JOB_COMPLETION_INDEX", "x")],
                "JOB_COMPLETION_INDEX `x` is not a whole number ≥ 0",
            ),
        ];
        for (spec, vars, says) in cases {
            let e = shard(spec, vars).expect_err(spec);
            assert!(e.to_string().contains(says), "{spec}: {e}");
        }
    }
}
