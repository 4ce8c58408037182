//! End-to-end test of `rapier-muscles reproduce`: every file it writes is there and parses,
//! with the contract's columns.
#![cfg(all(feature = "cli", feature = "f64"))]

mod common;
use common::cli::{read_csv, succeeds, temp_dir};

/// The paper's figures `reproduce` writes a CSV and plots of.
const FIGURES: [&str; 8] = [
    "fig4",
    "fig5_short",
    "fig5_long",
    "fig6_ks_small",
    "fig6_ks_large",
    "fig7_kp_small",
    "fig7_kp_large",
    "fig8",
];

fn contract_columns(muscles: &[&str], joints: &[&str]) -> Vec<String> {
    let mut cols: Vec<String> = muscles.iter().map(|m| format!("act_{m}_n")).collect();
    cols.extend(joints.iter().map(|j| format!("theta_{j}_rad")));
    for r in joints {
        for c in joints {
            cols.push(format!("stiffness_{r}_{c}_nm_per_rad"));
        }
    }
    cols.extend(muscles.iter().map(|m| format!("tension_{m}_n")));
    cols.extend(["stable", "at_limit", "slack", "steps", "converged"].map(String::from));
    cols
}

#[test]
fn reproduce_writes_every_file_and_they_parse() {
    let dir = temp_dir("reproduce");
    succeeds(&["reproduce", "--quick", "--out", dir.to_str().unwrap()]);
    let one = ["flexor", "extensor"];
    let two = [
        "base_flexor",
        "base_extensor",
        "outer_flexor",
        "outer_extensor",
    ];
    for stem in FIGURES {
        let (header, rows) = read_csv(&dir.join(format!("{stem}.csv")));
        let expected = if stem == "fig8" {
            contract_columns(&two, &["base", "outer"])
        } else {
            contract_columns(&one, &["base"])
        };
        for col in &expected {
            assert!(header.contains(col), "{stem}.csv lacks {col}: {header:?}");
        }
        assert_eq!(rows.len(), if stem == "fig8" { 81 } else { 25 });
        // `neutral` only where muscles are slack: a joint none pulls on, or zero tensions.
        let column = |name: &str| header.iter().position(|h| h == name).unwrap();
        let (kind, slack) = (column("kind"), column("slack"));
        for row in rows.iter().filter(|r| r[kind] == "neutral") {
            let tensions = header
                .iter()
                .zip(row)
                .filter(|(h, _)| h.starts_with("tension_"));
            let some_zero = tensions
                .clone()
                .any(|(_, t)| t.parse::<f64>().unwrap() == 0.0);
            assert!(
                row[slack] == "true" || some_zero,
                "{stem}: taut neutral {row:?}"
            );
        }
        for row in &rows {
            for (h, v) in header.iter().zip(row) {
                if h.starts_with("theta_")
                    || h.starts_with("stiffness_")
                    || h.starts_with("tension_")
                {
                    assert!(v.parse::<f64>().unwrap().is_finite(), "{stem} {h} = {v}");
                }
                if let (false, Ok(x)) = (h == "steps", v.parse::<f64>()) {
                    // The shortest text that reads back to the value (24 characters at most).
                    let shortest = [x.to_string(), format!("{x:e}")]
                        .into_iter()
                        .min_by_key(String::len)
                        .unwrap();
                    assert_eq!(*v, shortest, "{stem} {h}");
                }
            }
        }
    }
    let mut names: Vec<String> = Vec::new();
    for stem in FIGURES
        .into_iter()
        .chain(["audit_one_dof", "audit_two_dof"])
    {
        names.push(format!("{stem}.svg"));
        names.push(format!("{stem}.png"));
    }
    for name in names.iter().filter(|n| n.ends_with(".svg")) {
        let text = std::fs::read_to_string(dir.join(name)).unwrap();
        roxmltree::Document::parse(&text).unwrap_or_else(|e| panic!("{name}: {e}"));
    }
    for name in names.iter().filter(|n| n.ends_with(".png")) {
        let file = std::fs::File::open(dir.join(name)).unwrap();
        let mut reader = png::Decoder::new(std::io::BufReader::new(file))
            .read_info()
            .unwrap();
        let mut buffer = vec![0; reader.output_buffer_size().unwrap()];
        let info = reader.next_frame(&mut buffer).unwrap();
        assert!(info.width > 100 && info.height > 100, "{name}");
    }
    for t in 1..=4 {
        assert!(std::fs::read_to_string(dir.join(format!("table{t}.md")))
            .unwrap()
            .contains("paper"));
        let json: serde_json::Value = serde_json::from_str(
            &std::fs::read_to_string(dir.join(format!("table{t}.json"))).unwrap(),
        )
        .unwrap();
        // Tables I and III by muscle, II and IV by joint; each over the seeds.
        let rows = if t % 2 == 1 { "muscles" } else { "joints" };
        assert!(json[rows].is_array(), "table{t}.json lacks {rows}");
        assert_eq!(json["seeds"].as_array().unwrap().len(), 10);
        assert!(!json["provenance"]["criterion"].is_null());
        assert!(json[rows][0].to_string().contains("median"));
    }
    let claims: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("claims.json")).unwrap()).unwrap();
    let build = &claims["provenance"]["build"];
    assert_eq!(build["version"], env!("CARGO_PKG_VERSION"));
    let commit = build["git_commit"].as_str().unwrap();
    let hex = commit.trim_end_matches("-modified");
    assert!(
        commit == "not a git checkout"
            || (hex.len() == 40 && hex.bytes().all(|b| b.is_ascii_hexdigit())),
        "{commit}"
    );
    assert!(build["profile"].as_str().unwrap().contains("opt-level"));
    // The claims name their arms: the paper's two and each figure's variant.
    assert_eq!(claims["provenance"]["arms"]["two-dof"]["name"], "two-dof");
    assert_eq!(
        claims["provenance"]["arms"]["variants"][1]["figure"],
        "fig5_short"
    );
    let all = claims["claims"].as_array().unwrap();
    for claim in all {
        for key in ["source", "text", "quantity", "ours", "test", "met"] {
            assert!(!claim[key].is_null(), "a claim lacks {key}: {claim}");
        }
    }
    // Every number of Tables I-IV is a claim: K_off, K_theta, K_k of the 6 muscles, the mean
    // and standard deviation of both errors of the 3 joints, each held to every seed.
    let count = |start: &str| {
        all.iter()
            .filter(|c| c["quantity"].as_str().unwrap().starts_with(start))
            .filter(|c| c["test"]["test"] == "same_order_every_seed")
            .count()
    };
    assert_eq!(
        [
            count("K_off"),
            count("standard deviation of"),
            count("mean of")
        ],
        [6, 6, 6]
    );
    let goal_range = all
        .iter()
        .find(|c| {
            c["quantity"]
                .as_str()
                .unwrap()
                .starts_with("ends of the paper's goal range")
        })
        .unwrap();
    assert_eq!(
        goal_range["met"], false,
        "-0.0908 N m/rad is beyond our arm"
    );
    for name in ["pps_one_dof.json", "pps_two_dof.json"] {
        let json: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(dir.join(name)).unwrap()).unwrap();
        assert_eq!(
            json["runs"].as_array().unwrap().len(),
            10,
            "{name}: one run per seed"
        );
        let joint = &json["runs"][0]["joints"][0];
        for key in ["name", "flexor", "extensor", "matrix"] {
            assert!(!joint[key].is_null(), "{name} lacks {key}");
        }
        for key in [
            "theta_err_mean",
            "theta_err_std",
            "k_err_mean",
            "k_err_std",
            "clamped",
        ] {
            assert!(joint["eval"][key].is_number(), "{name} eval lacks {key}");
        }
        assert_eq!(joint["matrix"].as_array().unwrap().len(), 2);
    }
    let manifest: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("manifest.json")).unwrap()).unwrap();
    assert_eq!(manifest["build"], *build);
    for key in [
        "arms",
        "seeds",
        "criterion",
        "method",
        "command",
        "wall_time_secs",
    ] {
        assert!(!manifest[key].is_null(), "manifest lacks {key}");
    }
    // The quick grid holds four of the short muscles' marginal rests, which the simulation
    // (the default method) does not reach: the report lists them and says why.
    assert_eq!(manifest["kinds"]["fig5_short"]["marginal"], 0);
    assert_eq!(manifest["kinds_differing_by_method"]["fig5_short"], 4);
    assert_eq!(manifest["kinds_differing_by_method"]["fig4"], 0);
    // Plots: legends beside the data with counts, overlaps counted, colour bars on the
    // quantity's scale (the audit's in rad from 0, not -1 to +1).
    let svg = |name: &str| std::fs::read_to_string(dir.join(name)).unwrap();
    let fig8 = svg("fig8.svg");
    assert!(fig8.contains("rest (") && fig8.contains("lie on top of others"));
    let audit = svg("audit_one_dof.svg");
    assert!(audit.contains("|angle error|") && !audit.contains(">+1<"));
    let report = std::fs::read_to_string(dir.join("report.md")).unwrap();
    assert_eq!(report.matches("a marginal rest: taut muscles").count(), 4);
    let unmet = all.iter().filter(|c| c["met"] == false).count();
    assert!(report.contains(&format!("Not met ({unmet} of {}):", all.len())));
    assert!(report.contains("## Where and why we differ from the paper"));
    assert!(report.contains("Verdicts that depend on which rows are counted"));
    assert!(report.contains("![") && report.contains("fig8.png") && report.contains("| met |"));
    // Nothing is left behind in the staging folder.
    let leftovers: Vec<_> = std::fs::read_dir(&dir)
        .unwrap()
        .flatten()
        .filter(|e| e.file_name().to_string_lossy().starts_with('.'))
        .collect();
    assert!(leftovers.is_empty());
    let _ = std::fs::remove_dir_all(&dir);
}
