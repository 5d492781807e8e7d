//! A persistent Python peer (`bench/mitsuba_worker.py`, `bench/embree_worker.py`): started once,
//! then asked for one job at a time, one JSON object per line each way, so its start-up, scene
//! loads and JIT compiles stay outside every timed job.

use std::io::{BufRead, BufReader, Write};
use std::process::{Child, ChildStdin, ChildStdout, Stdio};

use super::common::*;

pub(super) struct Worker {
    name: String,
    child: Child,
    stdin: ChildStdin,
    stdout: BufReader<ChildStdout>,
}

impl Worker {
    /// `python3 bench/<script>` (which installs its packages into bench/.venv on first use and
    /// re-executes itself there, keeping its pid); its messages go to our stderr.
    pub(super) fn start(script: &str) -> Result<Worker, String> {
        let path = repo().join("bench").join(script);
        let mut child = Command::new("python3")
            .arg(&path)
            .stdin(Stdio::piped())
            .stdout(Stdio::piped())
            .stderr(Stdio::inherit())
            .spawn()
            .map_err(|e| format!("cannot run python3 {}: {e}", path.display()))?;
        let (Some(stdin), Some(stdout)) = (child.stdin.take(), child.stdout.take()) else {
            return Err(format!("{script}: no pipes to the worker"));
        };
        Ok(Worker {
            name: script.to_string(),
            child,
            stdin,
            stdout: BufReader::new(stdout),
        })
    }

    pub(super) fn pid(&self) -> u32 {
        self.child.id()
    }

    pub(super) fn send(&mut self, req: &serde_json::Value) -> Result<(), String> {
        writeln!(self.stdin, "{req}")
            .and_then(|_| self.stdin.flush())
            .map_err(|e| {
                format!(
                    "{}: cannot send a request ({e}); see its messages above",
                    self.name
                )
            })
    }

    /// The next reply; a reply with `error` is an Err naming it.
    pub(super) fn recv(&mut self) -> Result<serde_json::Value, String> {
        let mut line = String::new();
        match self.stdout.read_line(&mut line) {
            Ok(0) => {
                let status = self.child.wait().map(|s| s.to_string()).unwrap_or_default();
                return Err(format!(
                    "{} exited ({status}) before replying; see its messages above",
                    self.name
                ));
            }
            Ok(_) => {}
            Err(e) => return Err(format!("{}: {e}", self.name)),
        }
        let v: serde_json::Value = serde_json::from_str(line.trim())
            .map_err(|e| format!("{}: unreadable reply ({e}): {line}", self.name))?;
        if let Some(err) = v.get("error").and_then(|e| e.as_str()) {
            return Err(format!("{}: {err}", self.name));
        }
        Ok(v)
    }

    pub(super) fn call(&mut self, req: serde_json::Value) -> Result<serde_json::Value, String> {
        self.send(&req)?;
        self.recv()
    }
}

impl Drop for Worker {
    fn drop(&mut self) {
        // Ask it to stop; if it cannot be asked, end it (it is our own child, by its handle).
        if self.call(serde_json::json!({"cmd": "quit"})).is_err() {
            let _ = self.child.kill();
        }
        let _ = self.child.wait();
    }
}

/// A number in a reply.
pub(super) fn num(v: &serde_json::Value, key: &str) -> Result<f64, String> {
    v.get(key)
        .and_then(|x| x.as_f64())
        .ok_or_else(|| format!("reply without `{key}`: {v}"))
}
