//! What a run will cost, checked before it allocates anything: memory against what this
//! machine has free, time against a day. A run over either is refused (status 2) with the
//! estimate; a long one says its estimate before it starts.

use anyhow::{bail, Result};
use rapier_muscles::analysis::RestMethod;

/// Above this estimated run time a run asks for `--long`, s.
pub const LONG_RUN_SECS: f64 = 24.0 * 3600.0;

/// Above this estimate the run says how long it will take before it starts, s.
const SAY_ESTIMATE_SECS: f64 = 60.0;

/// Rough cost of one two-dof rest state on one core, s (BENCHMARKS.md: 2.1 ms simulated, 45 us
/// static).
pub fn seconds_per_point(method: RestMethod) -> f64 {
    match method {
        RestMethod::Simulate => 2e-3,
        RestMethod::Static => 5e-5,
    }
}

/// Rough cost of one simulated step of a two-dof rig on one core, s.
pub const SECONDS_PER_STEP: f64 = 1e-5;

/// Rough heap size of a rest state of `muscles` muscles and `joints` joints, bytes: its
/// vectors of numbers and flags and their allocations.
pub fn rest_state_bytes(muscles: usize, joints: usize) -> f64 {
    let numbers = 2 * muscles + 3 * joints + joints * joints;
    let vectors = 8.0;
    (8 * numbers + muscles + 2 * joints) as f64 + vectors * 40.0 + 200.0
}

/// The worker threads of a run (`--threads`, or one per core).
pub fn threads(requested: Option<usize>) -> usize {
    requested.unwrap_or_else(|| {
        std::thread::available_parallelism().map_or(1, std::num::NonZeroUsize::get)
    })
}

/// A run's estimated cost.
pub struct Cost {
    /// Peak memory, bytes.
    pub bytes: f64,
    /// Time on one thread, s.
    pub secs: f64,
}

/// Refuses `what` (the arguments as the user gave them) if its memory is more than this
/// machine has free, or its time on `threads` threads more than a day without `long`;
/// `smaller` says how to make it fit.
pub fn check(what: &str, cost: &Cost, threads: usize, long: bool, smaller: &str) -> Result<()> {
    let secs = cost.secs / threads.max(1) as f64;
    let time = format!("about {} on {threads} thread(s)", duration(secs));
    if let Some(free) = free_memory_bytes() {
        if cost.bytes > free {
            bail!(
                "{what} needs about {} of memory, more than the {} this machine has free (and \
                 would take {time}): {smaller}",
                bytes(cost.bytes),
                bytes(free)
            );
        }
    }
    if secs > LONG_RUN_SECS && !long {
        bail!("{what} would take {time}: {smaller}, or pass --long to run it anyway");
    }
    if secs > SAY_ESTIMATE_SECS {
        errln!("{what}: estimated {time}, {} of memory", bytes(cost.bytes));
    }
    Ok(())
}

/// The memory this process can still use, bytes: `MemAvailable` of /proc/meminfo, or less
/// where a cgroup (a container, a Slurm job) limits it; `None` where the system does not say.
fn free_memory_bytes() -> Option<f64> {
    let info = std::fs::read_to_string("/proc/meminfo").ok()?;
    let line = info.lines().find(|l| l.starts_with("MemAvailable:"))?;
    let kib: f64 = line.split_whitespace().nth(1)?.parse().ok()?;
    let available = kib * 1024.0;
    let read = |name: &str| -> Option<f64> {
        std::fs::read_to_string(format!("/sys/fs/cgroup/{name}"))
            .ok()?
            .trim()
            .parse()
            .ok()
    };
    // cgroup v2; `memory.max` is "max" (no limit) or a byte count.
    match (read("memory.max"), read("memory.current")) {
        (Some(max), Some(current)) => Some(available.min((max - current).max(0.0))),
        _ => Some(available),
    }
}

/// A byte count in the largest unit that keeps it at least 1 (decimal units).
fn bytes(n: f64) -> String {
    let units = ["kB", "MB", "GB", "TB", "PB", "EB"];
    if n < 1000.0 {
        return format!("{n:.0} bytes");
    }
    let mut value = n / 1000.0;
    let mut unit = 0;
    while value >= 1000.0 && unit + 1 < units.len() {
        value /= 1000.0;
        unit += 1;
    }
    format!("{value:.3} {}", units[unit])
}

/// A duration in seconds, minutes, hours, days or years.
fn duration(secs: f64) -> String {
    const UNITS: [(f64, &str); 4] = [
        (365.25 * 86400.0, "years"),
        (86400.0, "days"),
        (3600.0, "hours"),
        (60.0, "minutes"),
    ];
    for (size, name) in UNITS {
        if secs >= size {
            return format!("{:.3} {name}", secs / size);
        }
    }
    format!("{secs:.3} s")
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn estimates_read_in_their_units() {
        assert_eq!(bytes(24e12), "24.000 TB");
        assert_eq!(bytes(512.0), "512 bytes");
        assert_eq!(duration(90.0), "1.500 minutes");
        assert_eq!(duration(2.0 * 86400.0), "2.000 days");
        assert_eq!(duration(2.0), "2.000 s");
    }

    #[test]
    fn over_memory_or_a_day_is_refused_and_long_lifts_only_the_day() {
        let day = Cost {
            bytes: 1.0,
            secs: 3.0 * LONG_RUN_SECS,
        };
        let message = check("run", &day, 2, false, "give fewer")
            .unwrap_err()
            .to_string();
        assert!(message.contains("1.500 days on 2 thread(s)"), "{message}");
        assert!(check("run", &day, 2, true, "give fewer").is_ok());
        if free_memory_bytes().is_some() {
            let huge = Cost {
                bytes: 1e30,
                secs: 1.0,
            };
            let message = check("run", &huge, 1, true, "give fewer")
                .unwrap_err()
                .to_string();
            assert!(
                message.contains("1000000000000.000 EB of memory"),
                "{message}"
            );
        }
    }
}
