//! Sweeps past one machine: `sweep --shard I/N` slices, `merge` joins them into the bytes of the
//! unsharded run and refuses shards of another sweep or a missing one, `--resume` leaves
//! complete shards alone, and sweeps too large to count or to run are refused before they start.
#![cfg(all(feature = "cli", feature = "f64"))]

mod common;
use common::cli::{fails_with, json_of, succeeds, temp_dir};
use std::path::Path;

const SWEEP: [&str; 7] = [
    "sweep", "--arm", "two-dof", "--levels", "3", "--method", "static",
];

fn sweep_into(dir: &Path, extra: &[&str]) -> serde_json::Value {
    let mut args: Vec<&str> = SWEEP.to_vec();
    args.extend(extra);
    args.extend(["--out", dir.to_str().unwrap(), "--json"]);
    json_of(&args)
}

#[test]
fn four_shards_merge_into_the_bytes_of_the_unsharded_sweep() {
    let dir = temp_dir("shards");
    let whole = dir.join("whole");
    let parts = dir.join("parts");
    assert_eq!(sweep_into(&whole, &[])["points"], 81);
    let mut rows = 0;
    for shard in ["1/4", "2/4", "3/4", "4/4"] {
        rows += sweep_into(&parts, &["--shard", shard])["points"]
            .as_u64()
            .unwrap();
    }
    assert_eq!(rows, 81);
    let merged = dir.join("merged");
    let summary = json_of(&[
        "merge",
        parts.to_str().unwrap(),
        "--out",
        merged.to_str().unwrap(),
        "--json",
    ]);
    assert_eq!(summary["points"], 81);
    let bytes = |d: &Path| std::fs::read(d.join("sweep.csv")).unwrap();
    assert_eq!(bytes(&merged), bytes(&whole));
    // The provenance of the merged file is the unsharded run's.
    let sidecar = |d: &Path| -> serde_json::Value {
        serde_json::from_str(&std::fs::read_to_string(d.join("sweep.json")).unwrap()).unwrap()
    };
    assert_eq!(sidecar(&merged)["sweep"], sidecar(&whole)["sweep"]);
    assert_eq!(sidecar(&whole)["sweep"]["method"], "static");
    assert_eq!(sidecar(&whole)["sweep"]["plan"]["levels"], 3);
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn a_missing_or_foreign_shard_fails_the_merge_and_resume_completes_it() {
    let dir = temp_dir("resume");
    let parts = dir.join("parts");
    for shard in ["1/3", "2/3", "3/3"] {
        sweep_into(&parts, &["--shard", shard]);
    }
    let parts_arg = parts.to_str().unwrap();
    let merged = dir.join("merged");
    let merged_arg = merged.to_str().unwrap();
    // A lost shard: the merge names it and writes nothing.
    std::fs::remove_file(parts.join("sweep-shard-2-of-3.csv")).unwrap();
    fails_with(&["merge", parts_arg, "--out", merged_arg], "shard 2/3");
    assert!(!merged.join("sweep.csv").exists());
    std::fs::remove_file(parts.join("sweep-shard-2-of-3.json")).unwrap();
    fails_with(&["merge", parts_arg, "--out", merged_arg], "2/3 missing");
    // Rerunning every shard with --resume computes only the missing one.
    let mut resumed = Vec::new();
    for shard in ["1/3", "2/3", "3/3"] {
        resumed.push(sweep_into(&parts, &["--shard", shard, "--resume"])["resumed"].clone());
    }
    assert_eq!(resumed, [true, false, true]);
    succeeds(&["merge", parts_arg, "--out", merged_arg]);
    // A shard of another sweep (another method) is refused, by merge and by --resume.
    let other = dir.join("other");
    let mut args: Vec<&str> = SWEEP.to_vec();
    args[6] = "simulate";
    args.extend(["--shard", "1/3", "--out", other.to_str().unwrap()]);
    succeeds(&args);
    let foreign = other.join("sweep-shard-1-of-3.json");
    fails_with(
        &[
            "merge",
            foreign.to_str().unwrap(),
            parts.join("sweep-shard-2-of-3.json").to_str().unwrap(),
            parts.join("sweep-shard-3-of-3.json").to_str().unwrap(),
            "--out",
            merged_arg,
        ],
        "another sweep",
    );
    args.push("--resume");
    let mut on_parts = args.clone();
    let out_at = on_parts.iter().position(|a| *a == "--out").unwrap() + 1;
    on_parts[out_at] = parts_arg;
    fails_with(&on_parts, "different sweep");
    let _ = std::fs::remove_dir_all(&dir);
}

/// A value changed in a shard's CSV (same length, same row count) is caught by the SHA-256
/// its JSON records: `merge` refuses it and `--resume` computes the shard again.
#[test]
fn a_shard_changed_after_it_was_written_fails_its_hash() {
    let dir = temp_dir("hash");
    let parts = dir.join("parts");
    for shard in ["1/2", "2/2"] {
        sweep_into(&parts, &["--shard", shard]);
    }
    let csv = parts.join("sweep-shard-2-of-2.csv");
    let original = std::fs::read_to_string(&csv).unwrap();
    let at = original
        .rfind(|c: char| c.is_ascii_digit() && c != '9')
        .unwrap();
    let mut changed = original.clone().into_bytes();
    changed[at] += 1;
    std::fs::write(&csv, &changed).unwrap();
    assert_eq!(changed.len(), original.len());
    let merged = dir.join("merged");
    let (parts_arg, merged_arg) = (parts.to_str().unwrap(), merged.to_str().unwrap());
    fails_with(&["merge", parts_arg, "--out", merged_arg], "SHA-256");
    assert!(!merged.exists(), "a failed merge leaves no folder");
    let rerun = sweep_into(&parts, &["--shard", "2/2", "--resume"]);
    assert_eq!(rerun["resumed"], false);
    assert_eq!(std::fs::read_to_string(&csv).unwrap(), original);
    succeeds(&["merge", parts_arg, "--out", merged_arg]);
    let sidecar: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(merged.join("sweep.json")).unwrap()).unwrap();
    let recorded = sidecar["csv_sha256"].as_str().unwrap();
    assert_eq!(recorded.len(), 64);
    assert!(recorded.bytes().all(|b| b.is_ascii_hexdigit()));
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn sweeps_too_large_to_count_or_to_run_are_refused_before_they_start() {
    let dir = temp_dir("large");
    let out = dir.join("out");
    let out_arg = out.to_str().unwrap();
    fails_with(
        &[
            "sweep", "--arm", "two-dof", "--levels", "1000000", "--out", out_arg,
        ],
        "more points than can be counted",
    );
    fails_with(
        &["sweep", "--random", "1000000000000", "--out", out_arg],
        "--shard I/N",
    );
    fails_with(
        &[
            "sweep", "--random", "10", "--shard", "5/4", "--out", out_arg,
        ],
        "1 <= I <= N",
    );
    assert!(!out.exists(), "a refused sweep created its folder");
    let _ = std::fs::remove_dir_all(&dir);
}
