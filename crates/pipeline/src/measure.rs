//! Process measurements for the run report, read from `/proc` (Linux; `None` elsewhere).
//!
//! * CPU time: `utime + stime` of `/proc/self/stat`, the whole process (every thread), in
//!   clock ticks of `USER_HZ`. `USER_HZ` is 100 on every Linux architecture's user ABI
//!   (`sysconf(_SC_CLK_TCK)`, which would need `libc` and `unsafe`), so the resolution is
//!   10 ms. `getrusage` would give microseconds but needs `unsafe`, which the workspace forbids.
//! * Peak memory: `VmHWM` of `/proc/self/status`, the process's resident high-water mark. It
//!   is process-wide; before each stage the mark is reset by writing `5` to
//!   `/proc/self/clear_refs` (Linux >= 4.0), so a stage's figure is the peak *during* that
//!   stage (including whatever earlier stages still hold). Where the reset is refused the
//!   figure is the peak since the process started.

use std::time::Instant;

/// Clock ticks per second of `/proc/self/stat` times (Linux's fixed `USER_HZ`).
const USER_HZ: f64 = 100.0;

/// Process CPU time (user + system, all threads) in seconds.
pub fn cpu_seconds() -> Option<f64> {
    let stat = std::fs::read_to_string("/proc/self/stat").ok()?;
    // The command name (field 2) is in parentheses and may contain spaces; fields after it are
    // numbered from 3 (state). utime and stime are fields 14 and 15.
    let rest = &stat[stat.rfind(')')? + 1..];
    let fields: Vec<&str> = rest.split_whitespace().collect();
    let utime: f64 = fields.get(11)?.parse().ok()?;
    let stime: f64 = fields.get(12)?.parse().ok()?;
    Some((utime + stime) / USER_HZ)
}

/// The process's peak resident memory in bytes (`VmHWM`).
pub fn peak_rss_bytes() -> Option<u64> {
    let status = std::fs::read_to_string("/proc/self/status").ok()?;
    let line = status.lines().find(|l| l.starts_with("VmHWM:"))?;
    let kb: u64 = line.split_whitespace().nth(1)?.parse().ok()?;
    Some(kb * 1024)
}

/// Resets the peak to the current resident size; `false` when the kernel refuses.
pub fn reset_peak() -> bool {
    std::fs::write("/proc/self/clear_refs", b"5").is_ok()
}

/// A running measurement of wall and CPU time.
pub struct Probe {
    wall: Instant,
    cpu: Option<f64>,
}

/// What a [`Probe`] measured.
#[derive(Debug, Clone, Copy, Default)]
pub struct Measured {
    /// Wall time, seconds.
    pub wall_s: f64,
    /// CPU time, seconds.
    pub cpu_s: Option<f64>,
    /// Peak resident memory during the probe (see the module doc), bytes.
    pub peak_rss_bytes: Option<u64>,
}

impl Probe {
    /// Starts measuring (and resets the memory peak).
    pub fn start() -> Self {
        reset_peak();
        Self { wall: Instant::now(), cpu: cpu_seconds() }
    }

    /// Stops.
    pub fn stop(&self) -> Measured {
        let wall_s = self.wall.elapsed().as_secs_f64();
        let cpu_s = self.cpu.zip(cpu_seconds()).map(|(a, b)| (b - a).max(0.0));
        Measured { wall_s, cpu_s, peak_rss_bytes: peak_rss_bytes() }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    #[cfg(target_os = "linux")]
    fn reads_proc() {
        assert!(cpu_seconds().is_some());
        assert!(peak_rss_bytes().unwrap() > 0);
    }
}
