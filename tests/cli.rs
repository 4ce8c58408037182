//! End-to-end tests of the `rapier-muscles` binary in temporary folders.
#![cfg(all(feature = "cli", feature = "f64"))]

mod common;
use common::cli::{fails_with, json_of, read_csv, run, succeeds, temp_dir};

#[test]
fn rest_and_inverse_print_json_with_the_contract_keys() {
    let json = json_of(&["rest", "--arm", "two-dof", "--act", "0.5,0.5,1,0", "--json"]);
    for key in [
        "act_base_flexor_n",
        "theta_outer_rad",
        "stiffness_base_outer_nm_per_rad",
        "tension_outer_extensor_n",
        "stable",
        "at_limit",
        "slack",
        "steps",
        "converged",
    ] {
        assert!(!json[key].is_null(), "rest lacks {key}");
    }
    assert!((json["theta_outer_rad"].as_f64().unwrap() - 0.98115604).abs() < 1e-7);
    let json = json_of(&[
        "inverse",
        "--arm",
        "one-dof",
        "--goal",
        "0.3,-0.06",
        "--json",
    ]);
    assert_eq!(json["reachable"], serde_json::json!(true));
    assert!((json["theta_base_rad"].as_f64().unwrap() - 0.3).abs() < 1e-9);
    assert!((json["stiffness_base_base_nm_per_rad"].as_f64().unwrap() + 0.06).abs() < 1e-9);
}

#[test]
fn the_inverse_table_says_reached_or_nearest() {
    let reached = succeeds(&["inverse", "--goal", "0.09,-0.06"]);
    let table = String::from_utf8_lossy(&reached.stdout);
    assert!(table.starts_with("reachable\n"), "{table}");
    assert!(
        table.contains(" reached (0.0900000000, -0.0600000000)"),
        "{table}"
    );
    let nearest = run(&["inverse", "--goal", "0.5,-0.2"]);
    let table = String::from_utf8_lossy(&nearest.stdout);
    assert_eq!(nearest.status.code(), Some(2));
    assert!(table.starts_with("UNREACHABLE"), "{table}");
    assert!(
        table.contains(" nearest (") && !table.contains(" reached ("),
        "{table}"
    );
}

/// What stdout's JSON came from: the build, the arm with its overrides, method, criterion and the
/// command line.
#[test]
fn rest_and_inverse_json_carry_their_provenance() {
    let rest = json_of(&[
        "rest", "--arm", "one-dof", "--act", "0.5,0.2", "--set", "kp=7", "--json",
    ]);
    let inverse = json_of(&[
        "inverse",
        "--arm",
        "one-dof",
        "--goal",
        "0.3,-0.06",
        "--set",
        "kp=7",
        "--json",
    ]);
    for (json, method) in [(&rest, "simulate"), (&inverse, "static")] {
        let p = &json["provenance"];
        assert_eq!(p["build"]["version"], env!("CARGO_PKG_VERSION"));
        assert_eq!(p["method"], method);
        assert_eq!(p["overrides"], serde_json::json!(["kp=7"]));
        assert_eq!(p["arm"]["muscles"][0]["kp"], serde_json::json!(7.0));
        assert!(!p["criterion"].is_null());
        assert!(p["command"].to_string().contains("--set"));
    }
}

#[test]
fn sweep_and_pps_write_their_files() {
    let dir = temp_dir("sweep");
    let d = dir.to_str().unwrap();
    succeeds(&[
        "sweep", "--arm", "one-dof", "--levels", "4", "--set", "ks=27.2", "--method", "static",
        "--out", d,
    ]);
    let (header, rows) = read_csv(&dir.join("sweep.csv"));
    assert_eq!(rows.len(), 16);
    assert_eq!(&header[..2], ["act_flexor_n", "act_extensor_n"]);
    succeeds(&[
        "sweep", "--arm", "two-dof", "--random", "6", "--seed", "9", "--out", d, "--json",
    ]);
    let (_, rows) = read_csv(&dir.join("sweep.csv"));
    assert_eq!(rows.len(), 6);
    let json = json_of(&[
        "pps",
        "--arm",
        "one-dof",
        "--calibrations",
        "20",
        "--targets",
        "4",
        "--method",
        "static",
        "--out",
        d,
        "--json",
    ]);
    assert_eq!(json["joints"][0]["name"], "base");
    assert!(dir.join("pps.json").exists());
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn a_printed_preset_is_a_working_model_file() {
    let dir = temp_dir("arm");
    let out = succeeds(&["arm", "two-dof"]);
    let path = dir.join("mine.toml");
    std::fs::write(&path, &out.stdout).unwrap();
    let json = json_of(&[
        "rest",
        "--arm",
        path.to_str().unwrap(),
        "--act",
        "1,0,0,1",
        "--json",
    ]);
    assert!((json["theta_base_rad"].as_f64().unwrap() - 0.98115604).abs() < 1e-7);
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn reruns_and_thread_counts_give_bit_identical_files() {
    let dir = temp_dir("determinism");
    let mut outputs = Vec::new();
    for (i, threads) in ["1", "2", "2"].iter().enumerate() {
        let out_dir = dir.join(format!("run{i}"));
        let d = out_dir.to_str().unwrap();
        succeeds(&[
            "sweep",
            "--arm",
            "two-dof",
            "--random",
            "12",
            "--seed",
            "4",
            "--threads",
            threads,
            "--out",
            d,
        ]);
        let pps = run(&[
            "pps",
            "--arm",
            "one-dof",
            "--calibrations",
            "12",
            "--targets",
            "3",
            "--threads",
            threads,
            "--out",
            d,
            "--json",
        ]);
        assert!(pps.status.success());
        // Everything but the recorded command line (which names the thread count and folder).
        let mut pps: serde_json::Value = serde_json::from_slice(&pps.stdout).unwrap();
        pps["provenance"]["command"] = serde_json::Value::Null;
        outputs.push((
            std::fs::read(out_dir.join("sweep.csv")).unwrap(),
            serde_json::to_string(&pps).unwrap(),
        ));
    }
    assert_eq!(outputs[0], outputs[1], "1 vs 2 threads");
    assert_eq!(outputs[1], outputs[2], "rerun");
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn an_arm_without_parallel_springs_rests() {
    // kp = 0: each muscle's steady tension is its activation.
    let out = json_of(&[
        "rest", "--arm", "one-dof", "--act", "0.6,0.4", "--set", "kp=0", "--json",
    ]);
    assert_eq!(out["converged"], serde_json::Value::Bool(true), "{out}");
}

#[test]
fn simulate_writes_the_time_series_of_a_schedule_with_provenance_a_plot_and_poses() {
    let dir = temp_dir("simulate");
    let schedule = dir.join("schedule.csv");
    std::fs::write(
        &schedule,
        "time_s,bf,be,of,oe\n0,0.8,0.2,0.3,0.6\n1,0.2,0.7,0.6,0.1\n",
    )
    .unwrap();
    let out = dir.join("out");
    let summary = json_of(&[
        "simulate",
        "--arm",
        "two-dof",
        "--schedule",
        schedule.to_str().unwrap(),
        "--duration",
        "3",
        "--every",
        "3",
        "--out",
        out.to_str().unwrap(),
        "--json",
    ]);
    // 90 steps of 1/30 s, every third kept, plus the start.
    assert_eq!(summary["samples"], 31);
    let (header, rows) = read_csv(&out.join("trajectory.csv"));
    assert_eq!(header[0], "time_s");
    for column in [
        "theta_outer_rad",
        "omega_base_rad_per_s",
        "tension_base_flexor_n",
        "length_outer_extensor_m",
        "lengthening_outer_extensor_m_per_s",
    ] {
        assert!(header.iter().any(|h| h == column), "{column} in {header:?}");
    }
    assert_eq!(rows.len(), 31);
    let act = header
        .iter()
        .position(|h| h == "act_base_flexor_n")
        .unwrap();
    assert_eq!(rows[0][act], "0.8");
    assert_eq!(rows[30][act], "0.2");
    assert_eq!(rows[30][0], "3");
    assert!(rows.iter().flatten().all(|v| v != "-0"), "a -0 in the CSV");
    let sidecar: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("trajectory.json")).unwrap())
            .unwrap();
    assert_eq!(sidecar["arm"]["name"], "two-dof");
    assert_eq!(sidecar["run"]["every_steps"], 3);
    assert!(sidecar["build"]["git_commit"].is_string() && sidecar["command"].is_array());
    let poses = std::fs::read_to_string(out.join("poses.svg")).unwrap();
    let doc = roxmltree::Document::parse(&poses).unwrap();
    let nested = doc
        .root_element()
        .children()
        .filter(|n| n.has_tag_name("svg"))
        .count();
    assert_eq!(nested, 6);
    for plot in ["trajectory.svg", "trajectory.png"] {
        assert!(
            std::fs::metadata(out.join(plot)).unwrap().len() > 1000,
            "{plot}"
        );
    }
    fails_with(
        &[
            "simulate",
            "--arm",
            "two-dof",
            "--out",
            out.to_str().unwrap(),
        ],
        "--act",
    );
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn every_row_says_its_kind_and_rest_exits_3_on_an_unconverged_state() {
    let dir = temp_dir("kinds");
    let model = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/examples/models/one_dof_short_muscles.toml"
    );
    // Short muscles at (0.1, 0.8): the arm creeps near -pi/2 until the 600 s cap.
    let rest = ["rest", "--arm", model, "--act", "0.1,0.8"];
    let out = run(&rest);
    assert_eq!(out.status.code(), Some(3), "{out:?}");
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(stdout.contains("kind: unconverged"), "{stdout}");
    assert!(String::from_utf8_lossy(&out.stderr).contains("--allow-unconverged"));
    let mut allowed = rest.to_vec();
    allowed.extend(["--allow-unconverged", "--json"]);
    assert_eq!(json_of(&allowed)["kind"], "unconverged");
    let record = json_of(&["rest", "--arm", "one-dof", "--act", "0.5,0.2", "--json"]);
    assert_eq!(record["kind"], "rest");
    // A sweep counts its rows per kind, in its summary, its sidecar and its kind column.
    let out_dir = dir.join("sweep");
    let summary = json_of(&[
        "sweep",
        "--arm",
        model,
        "--levels",
        "11",
        "--method",
        "static",
        "--out",
        out_dir.to_str().unwrap(),
        "--json",
    ]);
    let (header, rows) = read_csv(&out_dir.join("sweep.csv"));
    let kind = header.iter().position(|h| h == "kind").unwrap();
    let sidecar: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out_dir.join("sweep.json")).unwrap())
            .unwrap();
    let mut total = 0;
    for name in [
        "rest",
        "at_limit",
        "neutral",
        "marginal",
        "unstable",
        "unconverged",
    ] {
        let count = rows.iter().filter(|r| r[kind] == name).count();
        assert_eq!(summary["kinds"][name], count, "{name}");
        assert_eq!(sidecar["kinds"][name], count, "{name}");
        total += count;
    }
    assert_eq!(total, 121);
    assert!(
        summary["kinds"]["at_limit"].as_u64().unwrap() > 0,
        "{summary}"
    );
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn pps_json_records_its_provenance() {
    let dir = temp_dir("provenance");
    succeeds(&[
        "pps",
        "--arm",
        "one-dof",
        "--calibrations",
        "8",
        "--targets",
        "4",
        "--method",
        "static",
        "--seed",
        "5",
        "--set",
        "ks=20",
        "--out",
        dir.to_str().unwrap(),
    ]);
    let pps: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("pps.json")).unwrap()).unwrap();
    let provenance = &pps["provenance"];
    assert_eq!(provenance["build"]["version"], env!("CARGO_PKG_VERSION"));
    assert_eq!(provenance["overrides"][0], "ks=20");
    assert_eq!(provenance["arm"]["muscles"][0]["ks"], 20.0);
    assert_eq!(provenance["method"], "static");
    assert_eq!(provenance["seed"], 5);
    assert!(provenance["criterion"]["tension_change_n"].is_number());
    assert!(provenance["command"]
        .as_array()
        .unwrap()
        .iter()
        .any(|a| a == "--calibrations"));
    let _ = std::fs::remove_dir_all(&dir);
}
