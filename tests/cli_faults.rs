//! Faults: bad input, a killed or interrupted run, a full disk, a closed pipe or a full
//! stderr, counts that cannot be run, numbers that start with a minus. Each ends with a message
//! in words naming what failed and its status (2; 130 after a signal; the shell's for a closed
//! pipe), and leaves no partial results or folder the run made.
#![cfg(all(feature = "cli", feature = "f64"))]

mod common;
use common::cli::{bin, fails_with, run, succeeds, temp_dir};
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

#[test]
fn a_killed_reproduce_leaves_no_partial_files_and_a_rerun_completes() {
    let dir = temp_dir("killed");
    let mut child = bin()
        .args(["reproduce", "--out", dir.to_str().unwrap()])
        .spawn()
        .unwrap();
    std::thread::sleep(std::time::Duration::from_millis(400));
    let _ = child.kill();
    let _ = child.wait();
    let visible: Vec<String> = std::fs::read_dir(&dir)
        .unwrap()
        .flatten()
        .map(|e| e.file_name().to_string_lossy().to_string())
        .filter(|n| !n.starts_with('.'))
        .collect();
    // Either nothing was committed yet, or the run had finished: never a partial set.
    assert!(visible.is_empty() || visible.len() == 41, "{visible:?}");
    succeeds(&["reproduce", "--quick", "--out", dir.to_str().unwrap()]);
    let hidden: Vec<_> = std::fs::read_dir(&dir)
        .unwrap()
        .flatten()
        .filter(|e| e.file_name().to_string_lossy().starts_with('.'))
        .collect();
    assert!(
        hidden.is_empty(),
        "the killed run's staging folder was not cleaned"
    );
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn bad_input_ends_with_a_clear_message_and_status_2() {
    let dir = temp_dir("errors");
    let write = |name: &str, text: &str| {
        let p = dir.join(name);
        std::fs::write(&p, text).unwrap();
        p.to_str().unwrap().to_string()
    };
    let one_dof = String::from_utf8(run(&["arm", "one-dof"]).stdout).unwrap();
    fails_with(
        &["rest", "--arm", "three-dof", "--act", "1,0"],
        "unknown arm `three-dof`",
    );
    fails_with(
        &["rest", "--act", "1,0", "--set", "biceps.kp=2"],
        "no muscle named `biceps`",
    );
    let malformed = write(
        "malformed.toml",
        "name = \"x\"\n[[bodies]]\nname = \"base\"\nlength_m = = 0.4\n",
    );
    fails_with(
        &["rest", "--arm", &malformed, "--act", "1,0"],
        "line 4, column 12",
    );
    let hand_written = include_str!("../examples/models/one_dof_short_muscles.toml");
    let one_point = write(
        "one_point.toml",
        &hand_written.replacen(", { body = \"base\", point = [0.3, 0.0] }]", "]", 1),
    );
    fails_with(
        &["rest", "--arm", &one_point, "--act", "1,0"],
        "at least two",
    );
    let coincident = write(
        "coincident.toml",
        &one_dof.replacen("point = [0.0, 0.1]", "point = [0.3, 0.0]", 1),
    );
    fails_with(&["rest", "--arm", &coincident, "--act", "1,0"], "coincide");
    let undefined = write(
        "undefined.toml",
        &one_dof.replacen("body = \"base\"", "body = \"forearm\"", 1),
    );
    fails_with(
        &["rest", "--arm", &undefined, "--act", "1,0"],
        "`forearm`, which is not defined",
    );
    fails_with(&["rest", "--act", "1,0", "--set", "kp=-1"], "at least 0");
    fails_with(&["rest", "--act", "1,0", "--set", "ks=0"], "greater than 0");
    fails_with(
        &["rest", "--act", "1,0", "--set", "b=NaN"],
        "greater than 0",
    );
    fails_with(&["rest", "--act", "1.5,0"], "outside [0, 1]");
    fails_with(&["rest", "--act", "0.5"], "needs 2");
    fails_with(&["rest", "--act", "0.5,x"], "`x` is not a number");
    fails_with(
        &["sweep", "--levels", "0", "--out", dir.to_str().unwrap()],
        "at least 2",
    );
    fails_with(
        &["sweep", "--levels", "1", "--out", dir.to_str().unwrap()],
        "at least 2",
    );
    let file = write("a_file", "");
    fails_with(
        &["sweep", "--levels", "3", "--out", &format!("{file}/sub")],
        "cannot create the output folder",
    );
    fails_with(
        &["inverse", "--goal", "0.5,-0.2"],
        "outside the reachable envelope",
    );
    fails_with(
        &["inverse", "--goal", "0.5"],
        "needs an angle and a stiffness",
    );
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn a_closed_pipe_ends_quietly_with_the_shells_status_and_a_full_disk_is_an_error() {
    // A pipe whose reader is gone before the program starts: its first write fails.
    let (reader, writer) = std::io::pipe().unwrap();
    drop(reader);
    let out = bin()
        .args(["arm", "two-dof"])
        .stdout(writer)
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(141), "{out:?}");
    assert!(
        out.stderr.is_empty(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    if Path::new("/dev/full").exists() {
        let full = std::fs::OpenOptions::new()
            .write(true)
            .open("/dev/full")
            .unwrap();
        let out = bin()
            .args(["arm", "two-dof"])
            .stdout(full)
            .output()
            .unwrap();
        assert_eq!(out.status.code(), Some(2));
        let message = String::from_utf8_lossy(&out.stderr);
        assert!(message.contains("No space left"), "{message}");
    }
}

#[test]
fn negative_numbers_parse_in_lists_and_a_missing_file_says_so() {
    let out = run(&["rest", "--arm", "one-dof", "--act", "-0.1,0.5"]);
    assert_eq!(out.status.code(), Some(2));
    let message = String::from_utf8_lossy(&out.stderr);
    assert!(message.contains("activation -0.1 is outside"), "{message}");
    let out = run(&["rest", "--arm", "no/such/model.toml", "--act", "0.1,0.5"]);
    assert_eq!(out.status.code(), Some(2));
    let message = String::from_utf8_lossy(&out.stderr);
    assert!(
        message.contains("file not found: no/such/model.toml"),
        "{message}"
    );
}

#[test]
fn sigint_and_sigterm_remove_the_staging_folder_and_exit_130() {
    for signal in ["-INT", "-TERM"] {
        let dir = temp_dir(&format!("signal{signal}"));
        let mut child = bin()
            .args(["reproduce", "--out", dir.to_str().unwrap()])
            .stderr(std::process::Stdio::null())
            .spawn()
            .unwrap();
        // Wait for the run to start writing (its staging folder appears).
        let staging = || {
            std::fs::read_dir(&dir)
                .unwrap()
                .flatten()
                .any(|e| e.file_name().to_string_lossy().starts_with('.'))
        };
        for _ in 0..200 {
            if staging() {
                break;
            }
            std::thread::sleep(std::time::Duration::from_millis(10));
        }
        assert!(staging(), "the run never started");
        let pid = child.id().to_string();
        assert!(Command::new("kill")
            .args([signal, &pid])
            .status()
            .unwrap()
            .success());
        let status = child.wait().unwrap();
        assert_eq!(status.code(), Some(130), "{signal}: {status:?}");
        let left: Vec<_> = std::fs::read_dir(&dir).unwrap().flatten().collect();
        assert!(left.is_empty(), "{signal}: {left:?} left behind");
        let _ = std::fs::remove_dir_all(&dir);
    }
}
