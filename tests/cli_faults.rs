//! Faults around the run, not in the model: a full disk, a closed or full stderr, counts that
//! cannot be run, numbers that start with a minus. Each ends with status 2 and a message in
//! words naming what failed, and leaves no folder the run made.
#![cfg(all(feature = "cli", feature = "f64"))]

mod common;
use common::cli::{bin, fails_with, temp_dir};
use std::path::Path;
use std::process::{Command, Output};

/// Runs the binary with files limited to `blocks` * 512 bytes and SIGXFSZ ignored, so that a
/// write past the limit fails with EFBIG as a full disk fails with ENOSPC (no root, no mount).
fn with_file_size_limit(blocks: u32, args: &[&str]) -> Output {
    let bin = bin().get_program().to_owned();
    Command::new("sh")
        .arg("-c")
        .arg(format!(
            "trap '' XFSZ; ulimit -f {blocks}; exec \"$0\" \"$@\""
        ))
        .arg(bin)
        .args(args)
        .output()
        .unwrap()
}

#[track_caller]
fn fails_in_words(out: &Output, needles: &[&str]) {
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{stderr}");
    for needle in needles {
        assert!(stderr.contains(needle), "`{stderr}` lacks `{needle}`");
    }
    for debug_dump in ["Error(", "Custom {", "kind:", "panicked"] {
        assert!(!stderr.contains(debug_dump), "not in words: {stderr}");
    }
}

#[test]
fn a_full_disk_names_the_file_and_leaves_no_folder() {
    let dir = temp_dir("full-disk");
    let out = dir.join("made/by/the/run");
    let out_arg = out.to_str().unwrap();
    // Plots (the first figure's PNG is larger than 16 KB) and a sweep's CSV.
    let reproduce = with_file_size_limit(
        32,
        &[
            "reproduce",
            "--quick",
            "--method",
            "static",
            "--out",
            out_arg,
        ],
    );
    fails_in_words(&reproduce, &["cannot write", "File too large", out_arg]);
    let sweep = with_file_size_limit(
        4,
        &[
            "sweep", "--arm", "two-dof", "--levels", "5", "--method", "static", "--out", out_arg,
        ],
    );
    fails_in_words(&sweep, &["cannot write", "sweep.csv", "File too large"]);
    assert!(
        !dir.join("made").exists(),
        "the folders the failed runs made are gone"
    );
    // A folder that was there before is left, empty as it was.
    std::fs::create_dir_all(&out).unwrap();
    let again = with_file_size_limit(
        4,
        &[
            "sweep", "--levels", "21", "--method", "static", "--out", out_arg,
        ],
    );
    fails_in_words(&again, &["sweep.csv"]);
    assert_eq!(std::fs::read_dir(&out).unwrap().count(), 0);
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn a_failed_pps_run_leaves_no_folder() {
    let dir = temp_dir("failed-pps");
    let out = dir.join("pps");
    fails_with(
        &["pps", "--calibrations", "1", "--out", out.to_str().unwrap()],
        "the fit needs at least 3",
    );
    assert!(!out.exists());
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn a_full_or_closed_stderr_does_not_panic() {
    let full = || {
        std::fs::OpenOptions::new()
            .write(true)
            .open("/dev/full")
            .unwrap()
    };
    if !Path::new("/dev/full").exists() {
        return;
    }
    // An error message that cannot be written: still status 2, not a panic's 101.
    let failing = bin()
        .args(["rest", "--act", "0.5,x"])
        .stderr(full())
        .status()
        .unwrap();
    assert_eq!(failing.code(), Some(2));
    let good = bin()
        .args(["rest", "--act", "0.5,0.5"])
        .stderr(full())
        .output()
        .unwrap();
    assert_eq!(good.status.code(), Some(0));
    let (reader, writer) = std::io::pipe().unwrap();
    drop(reader);
    let closed = bin()
        .args(["rest", "--act", "0.5,x"])
        .stderr(writer)
        .status()
        .unwrap();
    assert_eq!(closed.code(), Some(2));
}

#[test]
fn counts_and_signs_are_read_as_given() {
    let dir = temp_dir("counts");
    let out = dir.join("never");
    let out_arg = out.to_str().unwrap();
    fails_with(
        &["sweep", "--threads", "0", "--levels", "3", "--out", out_arg],
        "at least 1 thread",
    );
    // `--duration -1` is a negative duration, not an unknown option.
    fails_with(
        &[
            "simulate",
            "--act",
            "0.5,0.5",
            "--duration",
            "-1",
            "--out",
            out_arg,
        ],
        "duration -1 s",
    );
    fails_with(
        &[
            "window",
            "--arm",
            "one-dof",
            "--strength",
            "-2",
            "--out",
            out_arg,
        ],
        "--strength -2",
    );
    assert!(!out.exists());
    let _ = std::fs::remove_dir_all(&dir);
}

/// Counts too large for memory or a day are refused before anything is allocated, with the
/// estimate, and leave no folder.
#[test]
fn runs_too_large_for_memory_or_a_day_are_refused_with_their_estimate() {
    let dir = temp_dir("budget");
    let out = dir.join("never");
    let out_arg = out.to_str().unwrap();
    fails_with(
        &["pps", "--calibrations", "1000000000000", "--out", out_arg],
        "needs about 588.000 TB of memory",
    );
    fails_with(
        &["pps", "--targets", "100000000000", "--out", out_arg],
        "--targets 100000000000 needs about",
    );
    fails_with(
        &[
            "simulate",
            "--act",
            "0.5,0.5",
            "--duration",
            "1e12",
            "--every",
            "1000000000",
            "--out",
            out_arg,
        ],
        "would take about 9.506 years",
    );
    fails_with(
        &[
            "simulate",
            "--act",
            "0.5,0.5",
            "--duration",
            "1e6",
            "--out",
            out_arg,
        ],
        "samples are too many",
    );
    fails_with(
        &[
            "sweep",
            "--arm",
            "two-dof",
            "--levels",
            "1000",
            "--threads",
            "2",
            "--out",
            out_arg,
        ],
        "would take about 31.688 years on 2 thread(s)",
    );
    assert!(!out.exists());
    let _ = std::fs::remove_dir_all(&dir);
}
