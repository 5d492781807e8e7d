//! Is the machine idle? Other processes' share of the CPU, from `/proc/stat` less the CPU time
//! of our own process tree (this process and the peer workers it started), so a benchmark job
//! starts only when nobody else is running and a job that someone else disturbed is known.
//!
//! A VM cannot see its host's contention except as `steal` time, which counts as busy here (no
//! process of ours is charged for it). Without `/proc/stat` (not Linux) the one-minute load
//! average stands in before a job and nothing can be said during one.

use std::time::{Duration, Instant};

/// Whole-machine CPU ticks (USER_HZ, summed over CPUs): (all, busy). Busy is everything but
/// `idle` and `iowait`.
fn machine_ticks() -> Option<(u64, u64)> {
    let s = std::fs::read_to_string("/proc/stat").ok()?;
    let line = s.lines().next()?.strip_prefix("cpu ")?;
    let f: Vec<u64> = line
        .split_whitespace()
        .filter_map(|x| x.parse().ok())
        .collect();
    // user nice system idle iowait irq softirq steal (guest time is already inside user).
    let all: u64 = f.iter().take(8).sum();
    let idle = f.get(3)? + f.get(4).copied().unwrap_or(0);
    Some((all, all.saturating_sub(idle)))
}

/// utime + stime of every thread of process `pid` (USER_HZ ticks), `None` if it is gone.
fn process_ticks(pid: &str) -> Option<u64> {
    let s = std::fs::read_to_string(format!("/proc/{pid}/stat")).ok()?;
    let rest = s.rsplit_once(')')?.1;
    let f: Vec<&str> = rest.split_whitespace().collect();
    Some(f.get(11)?.parse::<u64>().ok()? + f.get(12)?.parse::<u64>().ok()?)
}

fn load_average() -> Option<f64> {
    let s = std::fs::read_to_string("/proc/loadavg").ok()?;
    s.split_whitespace().next()?.parse().ok()
}

/// A point in time to measure the others' CPU share from.
#[derive(Clone, Copy)]
pub(super) struct Mark {
    machine: (u64, u64),
    own: u64,
}

/// Why a job did not count.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(super) enum Unfit {
    /// The machine never became idle within the timeout (the last share seen).
    NotIdle(f64),
    /// Others took more than the threshold while the job ran (their share).
    Disturbed(f64),
}

/// The idleness gate of the paired benchmarks: `max_busy` is the largest share of the whole
/// machine (0..1) others may use, `timeout` how long a job waits for that.
pub(super) struct Gate {
    pub(super) max_busy: f64,
    pub(super) timeout: Duration,
    /// The peer workers we started (this process is always counted).
    children: Vec<u32>,
}

impl Gate {
    pub(super) fn new(max_busy: f64, timeout: Duration) -> Self {
        Gate {
            max_busy,
            timeout,
            children: Vec::new(),
        }
    }

    /// Count process `pid` (a worker we started) as ours.
    pub(super) fn adopt(&mut self, pid: u32) {
        self.children.push(pid);
    }

    fn own_ticks(&self) -> u64 {
        let mine = process_ticks("self").unwrap_or(0);
        self.children
            .iter()
            .filter_map(|p| process_ticks(&p.to_string()))
            .sum::<u64>()
            + mine
    }

    pub(super) fn mark(&self) -> Option<Mark> {
        Some(Mark {
            machine: machine_ticks()?,
            own: self.own_ticks(),
        })
    }

    /// Others' share of the whole machine since `m` (0..1); `None` without `/proc/stat` or when
    /// no tick has passed.
    pub(super) fn others_since(&self, m: &Mark) -> Option<f64> {
        let (all, busy) = machine_ticks()?;
        let own = self.own_ticks();
        let d_all = all.checked_sub(m.machine.0)?;
        if d_all == 0 {
            return None;
        }
        let d_busy = busy.saturating_sub(m.machine.1);
        let d_own = own.saturating_sub(m.own);
        Some(d_busy.saturating_sub(d_own) as f64 / d_all as f64)
    }

    /// Others' share over the next `window`.
    fn sample(&self, window: Duration) -> Option<f64> {
        let m = self.mark()?;
        std::thread::sleep(window);
        self.others_since(&m)
    }

    /// Wait (sampling ~1 s at a time) until others use less than `max_busy` of the machine:
    /// Ok(the share seen), or Err(NotIdle) after `timeout`.
    pub(super) fn wait_idle(&self) -> Result<f64, Unfit> {
        let start = Instant::now();
        loop {
            let share = match self.sample(Duration::from_secs(1)) {
                Some(s) => s,
                // No /proc/stat: the load average per CPU (ours is idle between jobs).
                None => match load_average() {
                    Some(l) => {
                        l / std::thread::available_parallelism().map_or(1, |n| n.get()) as f64
                    }
                    None => return Ok(f64::NAN),
                },
            };
            if share <= self.max_busy {
                return Ok(share);
            }
            if start.elapsed() >= self.timeout {
                return Err(Unfit::NotIdle(share));
            }
        }
    }

    /// Run one timed job once the machine is idle: Ok((its result, others' share during it))
    /// or why it does not count.
    pub(super) fn job<T>(&self, f: impl FnOnce() -> T) -> Result<(T, f64), Unfit> {
        self.wait_idle()?;
        let m = self.mark();
        let out = f();
        let share = m.and_then(|m| self.others_since(&m)).unwrap_or(0.0);
        if share > self.max_busy {
            return Err(Unfit::Disturbed(share));
        }
        Ok((out, share))
    }
}

/// Counts of the rounds that did not count, by reason.
#[derive(Clone, Copy, Default, Debug)]
pub(super) struct Dropped {
    pub(super) disturbed: usize,
    pub(super) not_idle: usize,
}

impl Dropped {
    /// Count a dropped round and say why (`what`: which round).
    pub(super) fn add(&mut self, why: Unfit, what: &str) {
        match why {
            Unfit::NotIdle(s) => {
                self.not_idle += 1;
                println!(
                    "  {what} dropped: the machine was not idle in time (others {:.0} %)",
                    100.0 * s
                );
            }
            Unfit::Disturbed(s) => {
                self.disturbed += 1;
                println!(
                    "  {what} dropped: others used {:.0} % of the machine during a job",
                    100.0 * s
                );
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The whole machine's busy share since `m` beside the others' share.
    fn shares(gate: &Gate, m: &Mark) -> (f64, f64) {
        let (all, busy) = machine_ticks().unwrap();
        let d_all = (all - m.machine.0) as f64;
        (
            (busy - m.machine.1) as f64 / d_all,
            gate.others_since(m).unwrap(),
        )
    }

    #[test]
    fn an_adopted_busy_child_counts_as_ours() {
        // A child spinning on one CPU for 0.8 s is ≥ 1/ncpu of the machine's busy time (less
        // scheduling on a loaded machine); adopted, it is subtracted from the others' share.
        if machine_ticks().is_none() {
            return;
        }
        let ncpu = std::thread::available_parallelism().map_or(1, |n| n.get()) as f64;
        let mut child = std::process::Command::new("sh")
            .args(["-c", "while :; do :; done"])
            .spawn()
            .unwrap();
        let mut gate = Gate::new(1.0, Duration::from_secs(1));
        gate.adopt(child.id());
        let m = gate.mark().unwrap();
        let own0 = gate.own_ticks();
        std::thread::sleep(Duration::from_millis(800));
        let own = gate.own_ticks() - own0;
        let (busy, others) = shares(&gate, &m);
        let _ = child.kill();
        let _ = child.wait();
        // The child ran ≥ 0.2 s of the 0.8 s even on a loaded 2-core machine (own ≥ 20 ticks).
        assert!(own >= 20, "the child's ticks were not counted: {own}");
        assert!(
            busy - others >= 0.2 / ncpu,
            "busy {busy}, others {others}: the child's share was not subtracted"
        );
    }

    #[test]
    fn an_unadopted_busy_child_is_someone_else() {
        // The same child not adopted: its time is the others'.
        if machine_ticks().is_none() {
            return;
        }
        let ncpu = std::thread::available_parallelism().map_or(1, |n| n.get()) as f64;
        let mut child = std::process::Command::new("sh")
            .args(["-c", "while :; do :; done"])
            .spawn()
            .unwrap();
        let gate = Gate::new(1.0, Duration::from_secs(1));
        let m = gate.mark().unwrap();
        std::thread::sleep(Duration::from_millis(800));
        let (_, others) = shares(&gate, &m);
        let _ = child.kill();
        let _ = child.wait();
        assert!(others >= 0.2 / ncpu, "others {others}");
    }

    #[test]
    fn a_job_on_a_machine_busier_than_allowed_is_not_run() {
        // max_busy below zero: no machine is ever idle enough; the job waits out the timeout
        // and never runs.
        if machine_ticks().is_none() {
            return;
        }
        let gate = Gate::new(-1.0, Duration::from_millis(10));
        let mut ran = false;
        let r = gate.job(|| ran = true);
        assert!(matches!(r, Err(Unfit::NotIdle(_))), "{r:?}");
        assert!(!ran);
    }
}
