//! `trace-peer`'s flags: how many paired rounds, how idle the machine must be, threads, and
//! `--quick` (tiny sizes, to check the harness on a loaded machine; the README is not touched).

use std::time::Duration;

/// The flags that take a value (so `main` does not read the value as a section name).
pub const VALUE_FLAGS: [&str; 4] = ["--rounds", "--max-busy", "--idle-timeout", "--threads"];

#[derive(Clone, Debug, PartialEq)]
pub struct PeerOptions {
    /// Paired rounds per size (and per ray set): each a job of each renderer at every spp.
    pub rounds: usize,
    /// Others' largest share of the machine (0..1) before and during a job.
    pub max_busy: f64,
    /// How long a job waits for an idle machine before its round is dropped.
    pub idle_timeout: Duration,
    /// Threads of each renderer (ours: a rayon pool; Mitsuba: Dr.Jit's; Embree: worker processes).
    pub threads: usize,
    pub quick: bool,
}

impl Default for PeerOptions {
    fn default() -> Self {
        PeerOptions {
            rounds: 8,
            max_busy: 0.05,
            idle_timeout: Duration::from_secs(120),
            threads: 2,
            quick: false,
        }
    }
}

impl PeerOptions {
    /// From the benchmark's arguments (sections and other sections' flags are ignored).
    pub fn from_args(args: &[String]) -> Result<PeerOptions, String> {
        let mut o = PeerOptions::default();
        let mut it = args.iter();
        while let Some(a) = it.next() {
            let (flag, inline) = match a.split_once('=') {
                Some((f, v)) if f.starts_with("--") => (f, Some(v.to_string())),
                _ => (a.as_str(), None),
            };
            if flag == "--quick" {
                o.quick = true;
                continue;
            }
            if !VALUE_FLAGS.contains(&flag) {
                continue;
            }
            let Some(v) = inline.or_else(|| it.next().cloned()) else {
                return Err(format!("{flag} needs a value"));
            };
            let number = |what: &str| {
                v.parse::<f64>()
                    .ok()
                    .filter(|x| x.is_finite() && *x >= 0.0)
                    .ok_or_else(|| format!("{flag} {v}: not {what}"))
            };
            match flag {
                "--rounds" => {
                    o.rounds = v
                        .parse()
                        .ok()
                        .filter(|n| *n >= 1)
                        .ok_or_else(|| format!("--rounds {v}: not a whole number ≥ 1"))?
                }
                "--max-busy" => {
                    let p = number("a percentage")?;
                    if p > 100.0 {
                        return Err(format!("--max-busy {v}: a percentage is at most 100"));
                    }
                    o.max_busy = p / 100.0;
                }
                "--idle-timeout" => o.idle_timeout = Duration::from_secs_f64(number("seconds")?),
                "--threads" => {
                    o.threads = v
                        .parse()
                        .ok()
                        .filter(|n| (2..=256).contains(n))
                        // Mitsuba 3.9.1's Dr.Jit 1.5 never finishes a render with one worker
                        // thread (seen: `set_thread_count(1)`, the warm-up hangs idle).
                        .ok_or_else(|| {
                            format!(
                                "--threads {v}: not a whole number in 2..=256 (Dr.Jit hangs on 1)"
                            )
                        })?
                }
                _ => {}
            }
        }
        Ok(o)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn parse(a: &[&str]) -> Result<PeerOptions, String> {
        PeerOptions::from_args(&a.iter().map(|s| s.to_string()).collect::<Vec<_>>())
    }

    #[test]
    fn flags_in_both_spellings() {
        let o = parse(&["trace-peer", "--rounds", "3", "--max-busy=100", "--quick"]).unwrap();
        assert_eq!(o.rounds, 3);
        assert_eq!(o.max_busy, 1.0);
        assert!(o.quick);
        assert_eq!(o.threads, 2);
        assert_eq!(
            parse(&["--idle-timeout", "2.5"]).unwrap().idle_timeout,
            Duration::from_millis(2500)
        );
    }

    #[test]
    fn bad_values_are_refused_by_name() {
        for (args, word) in [
            (&["--rounds", "0"][..], "--rounds 0"),
            (&["--max-busy", "150"][..], "--max-busy 150"),
            (&["--threads", "x"][..], "--threads x"),
            (&["--threads", "1"][..], "--threads 1"),
            (&["--idle-timeout", "-1"][..], "--idle-timeout -1"),
            (&["--rounds"][..], "--rounds needs a value"),
        ] {
            let e = parse(args).unwrap_err();
            assert!(e.contains(word), "{e}");
        }
    }
}
