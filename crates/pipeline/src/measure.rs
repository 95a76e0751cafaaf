//! Process measurements for the run report, read from `/proc` (Linux; `None` elsewhere).
//!
//! * CPU time: `utime + stime` of `/proc/self/stat`, the whole process (every thread), in
//!   clock ticks of `USER_HZ`. `USER_HZ` is 100 on every Linux architecture's user ABI
//!   (`sysconf(_SC_CLK_TCK)`, which would need `libc` and `unsafe`), so the resolution is
//!   10 ms. `getrusage` would give microseconds but needs `unsafe`, which the workspace forbids.
//! * Peak memory: the process's resident high-water mark (`VmHWM` of `/proc/self/status`) is
//!   never reset, so the run's peak is the one `/usr/bin/time -v` and Slurm's accounting
//!   report. A stage's peak is that mark when the stage raised it; otherwise (an earlier stage
//!   set a higher mark) it is the largest resident size (`/proc/self/statm`) a sampling thread
//!   saw every [`SAMPLE_EVERY`] while the stage ran, which can miss a spike shorter than that.

use std::sync::Arc;
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::time::{Duration, Instant};

/// How often a stage's resident size is sampled: short enough to catch a stage's working set
/// (which lives for at least tens of milliseconds at scan size), long enough to cost nothing.
pub const SAMPLE_EVERY: Duration = Duration::from_millis(2);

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

/// The process's current resident memory in bytes (`/proc/self/statm`, pages of 4 KiB).
pub fn rss_bytes() -> Option<u64> {
    let statm = std::fs::read_to_string("/proc/self/statm").ok()?;
    let pages: u64 = statm.split_whitespace().nth(1)?.parse().ok()?;
    Some(pages * 4096)
}

/// A thread recording the largest resident size it sees until dropped.
struct Sampler {
    stop: Arc<AtomicBool>,
    peak: Arc<AtomicU64>,
    thread: Option<std::thread::JoinHandle<()>>,
}

impl Sampler {
    fn start() -> Option<Self> {
        let first = rss_bytes()?;
        let (stop, peak) = (Arc::new(AtomicBool::new(false)), Arc::new(AtomicU64::new(first)));
        let (s, p) = (stop.clone(), peak.clone());
        let thread = std::thread::Builder::new()
            .name("cubist-rss".into())
            .spawn(move || {
                while !s.load(Ordering::Relaxed) {
                    if let Some(rss) = rss_bytes() {
                        p.fetch_max(rss, Ordering::Relaxed);
                    }
                    std::thread::park_timeout(SAMPLE_EVERY);
                }
            })
            .ok()?;
        Some(Self { stop, peak, thread: Some(thread) })
    }

    /// The largest resident size seen, the current one included.
    fn finish(mut self) -> u64 {
        self.halt();
        self.peak.load(Ordering::Relaxed).max(rss_bytes().unwrap_or(0))
    }

    fn halt(&mut self) {
        self.stop.store(true, Ordering::Relaxed);
        if let Some(t) = self.thread.take() {
            t.thread().unpark();
            let _ = t.join();
        }
    }
}

impl Drop for Sampler {
    fn drop(&mut self) {
        self.halt();
    }
}

/// A running measurement of wall and CPU time.
pub struct Probe {
    wall: Instant,
    cpu: Option<f64>,
    mark: Option<u64>,
    sampler: Option<Sampler>,
}

/// What a [`Probe`] measured.
#[derive(Debug, Clone, Copy, Default)]
pub struct Measured {
    /// Wall time, seconds.
    pub wall_s: f64,
    /// CPU time, seconds.
    pub cpu_s: Option<f64>,
    /// Peak resident memory during the probe (see the module doc), bytes; for a probe
    /// started with [`Probe::start`], the process's peak so far.
    pub peak_rss_bytes: Option<u64>,
}

impl Probe {
    /// Starts measuring wall and CPU time; its peak is the process's.
    pub fn start() -> Self {
        Self { wall: Instant::now(), cpu: cpu_seconds(), mark: None, sampler: None }
    }

    /// Starts measuring a stage: also its own peak resident memory (see the module doc).
    pub fn sampled() -> Self {
        let mark = peak_rss_bytes();
        Self { sampler: Sampler::start(), mark, ..Self::start() }
    }

    /// Wall time so far, seconds.
    pub fn elapsed_s(&self) -> f64 {
        self.wall.elapsed().as_secs_f64()
    }

    /// Stops.
    pub fn stop(self) -> Measured {
        let wall_s = self.wall.elapsed().as_secs_f64();
        let cpu_s = self.cpu.zip(cpu_seconds()).map(|(a, b)| (b - a).max(0.0));
        let sampled = self.sampler.map(Sampler::finish);
        let mark = peak_rss_bytes();
        let peak_rss_bytes = match (self.mark, mark, sampled) {
            // The stage raised the process's mark: that is its peak (the kernel folds some
            // counters in lazily, so a sample may still be higher).
            (Some(before), Some(after), seen) if after > before => Some(after.max(seen.unwrap_or(0))),
            (_, _, Some(seen)) => Some(seen),
            (_, after, None) => after,
        };
        Measured { wall_s, cpu_s, peak_rss_bytes }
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

    /// A stage that allocates and touches 256 MiB, far more than the test process holds
    /// otherwise, reports a peak that includes it.
    #[test]
    #[cfg(target_os = "linux")]
    fn a_stage_peak_sees_its_own_allocation() {
        let probe = Probe::sampled();
        let block = vec![1u8; 256 << 20];
        std::thread::sleep(SAMPLE_EVERY * 3);
        let m = probe.stop();
        assert!(block.iter().all(|&b| b == 1));
        let peak = m.peak_rss_bytes.unwrap();
        assert!(peak >= 250 << 20, "peak {peak}");
    }
}
