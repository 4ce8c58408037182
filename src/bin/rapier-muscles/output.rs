//! Output folders written atomically, progress bars, and the CSV/JSON/Markdown formats.

use anyhow::{Context, Result};
use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};
use rapier_muscles::analysis::inverse::InverseResult;
use rapier_muscles::analysis::pps::{Calibration, Evaluation};
use rapier_muscles::analysis::{RestState, Stability};
use rapier_muscles::arm::ArmSpec;
use rapier_muscles::math::Real;
use serde_json::{json, Map, Value};
use std::path::{Path, PathBuf};
use std::sync::Mutex;

const STAGING_PREFIX: &str = ".rapier-muscles-staging-";

/// The staging folders of this process not yet committed or dropped, each with the folders
/// made for it (deepest first): what an interrupt removes.
static LIVE_STAGING: Mutex<Vec<(PathBuf, Vec<PathBuf>)>> = Mutex::new(Vec::new());

/// The exit status after SIGINT or SIGTERM (128 + SIGINT, as shells report an interrupt).
const INTERRUPTED_STATUS: i32 = 130;

/// On SIGINT or SIGTERM: removes this process's staging folders (no partial results are left),
/// then exits with status 130. Call once at start.
pub fn clean_up_on_interrupt() {
    let _ = ctrlc::set_handler(|| {
        // Waits for a commit under way (it holds the lock while it renames), so a folder is
        // either left as it was or complete.
        let removed = match LIVE_STAGING.lock() {
            Ok(live) => {
                for (staging, made) in live.iter() {
                    remove_staging(staging, made);
                }
                !live.is_empty()
            }
            Err(_) => false,
        };
        if removed {
            errln!("interrupted: nothing was written");
        } else {
            errln!("interrupted");
        }
        std::process::exit(INTERRUPTED_STATUS);
    });
}

fn set_live(staging: &Path, made: &[PathBuf], live: bool) {
    if let Ok(mut dirs) = LIVE_STAGING.lock() {
        dirs.retain(|(d, _)| d != staging);
        if live {
            dirs.push((staging.to_path_buf(), made.to_vec()));
        }
    }
}

/// Removes a staging folder and, while they are empty, the folders made for it: a run that
/// fails leaves the file system as it found it.
fn remove_staging(staging: &Path, made: &[PathBuf]) {
    let _ = std::fs::remove_dir_all(staging);
    for dir in made {
        match std::fs::remove_dir(dir) {
            Err(e) if e.kind() != std::io::ErrorKind::NotFound => break,
            _ => {}
        }
    }
}

/// An output folder whose files appear under their final names only when [`Self::commit`] runs:
/// everything is written into a hidden staging folder first, then renamed. A run that fails or
/// is killed leaves no partial file under a final name; a killed run's staging folder is removed
/// by the next run on the same machine, while runs still going (shards of one sweep writing into
/// one folder, on this machine or others) keep theirs.
pub struct OutputDir {
    dir: PathBuf,
    staging: PathBuf,
    /// The folders `create` made (deepest first): removed again if the run fails.
    made: Vec<PathBuf>,
    files: Mutex<Vec<String>>,
    committed: bool,
}

impl OutputDir {
    pub fn create(dir: &Path) -> Result<Self> {
        let made: Vec<PathBuf> = dir
            .ancestors()
            .take_while(|a| !a.as_os_str().is_empty() && !a.exists())
            .map(Path::to_path_buf)
            .collect();
        if let Err(error) = std::fs::create_dir_all(dir) {
            remove_staging(&dir.join(STAGING_PREFIX), &made);
            return Err(error).with_context(|| {
                format!(
                    "cannot create the output folder {}: choose a folder you can write to",
                    dir.display()
                )
            });
        }
        let host = host_name();
        if let Ok(entries) = std::fs::read_dir(dir) {
            for entry in entries.flatten() {
                let name = entry.file_name().to_string_lossy().to_string();
                if name
                    .strip_prefix(STAGING_PREFIX)
                    .is_some_and(|owner| is_abandoned(owner, &host))
                {
                    let _ = std::fs::remove_dir_all(entry.path());
                }
            }
        }
        let staging = dir.join(format!("{STAGING_PREFIX}{host}-{}", std::process::id()));
        // Registered before it exists: an interrupt from here on removes it.
        set_live(&staging, &made, true);
        if let Err(error) = std::fs::create_dir(&staging) {
            remove_staging(&staging, &made);
            set_live(&staging, &made, false);
            return Err(error).with_context(|| {
                format!(
                    "cannot write into the output folder {}: choose a folder you can write to",
                    dir.display()
                )
            });
        }
        Ok(Self {
            dir: dir.to_path_buf(),
            staging,
            made,
            files: Mutex::new(Vec::new()),
            committed: false,
        })
    }

    /// Where a file of this name is staged (for writers that want a path).
    pub fn staged_path(&self, name: &str) -> PathBuf {
        if let Ok(mut files) = self.files.lock() {
            if !files.iter().any(|f| f == name) {
                files.push(name.to_string());
            }
        }
        self.staging.join(name)
    }

    pub fn write_text(&self, name: &str, text: &str) -> Result<()> {
        let path = self.staged_path(name);
        std::fs::write(&path, text).with_context(|| format!("cannot write {}", path.display()))
    }

    pub fn write_csv(&self, name: &str, text: &str) -> Result<()> {
        self.write_text(name, text)
    }

    /// Moves every staged file to its final name; returns the names. An interrupt waits until
    /// every file is moved (the renames hold the interrupt handler's lock).
    pub fn commit(mut self) -> Result<Vec<String>> {
        let files = self.files.lock().map(|f| f.clone()).unwrap_or_default();
        let mut live = LIVE_STAGING.lock().unwrap_or_else(|e| e.into_inner());
        for name in &files {
            let from = self.staging.join(name);
            let to = self.dir.join(name);
            std::fs::rename(&from, &to)
                .with_context(|| format!("cannot move {} to {}", from.display(), to.display()))?;
        }
        let _ = std::fs::remove_dir_all(&self.staging);
        live.retain(|(d, _)| d != &self.staging);
        drop(live);
        self.committed = true;
        Ok(files)
    }
}

/// This machine's name (staging folders of runs on other machines sharing the folder are theirs).
fn host_name() -> String {
    std::fs::read_to_string("/proc/sys/kernel/hostname")
        .map(|h| h.trim().replace(['/', '-'], "_"))
        .ok()
        .filter(|h| !h.is_empty())
        .unwrap_or_else(|| "host".to_string())
}

/// `true` if the staging folder of `owner` (`HOST-PID`) belongs to a run that is gone: one on
/// this host whose process no longer exists (or a folder of an older naming).
fn is_abandoned(owner: &str, host: &str) -> bool {
    let Some((owner_host, pid)) = owner.rsplit_once('-') else {
        return true;
    };
    if owner_host != host || pid.parse::<u32>().is_err() {
        return owner_host == host;
    }
    let proc = Path::new("/proc");
    proc.is_dir() && !proc.join(pid).exists()
}

impl Drop for OutputDir {
    fn drop(&mut self) {
        if !self.committed {
            remove_staging(&self.staging, &self.made);
            set_live(&self.staging, &self.made, false);
        }
    }
}

/// A progress bar on stderr, hidden when stderr is not a terminal.
pub fn progress(total: u64, label: &str) -> ProgressBar {
    let bar = ProgressBar::with_draw_target(Some(total), ProgressDrawTarget::stderr());
    if let Ok(style) = ProgressStyle::with_template("{prefix:>14} [{bar:40}] {pos}/{len} {elapsed}")
    {
        bar.set_style(style.progress_chars("=> "));
    }
    bar.set_prefix(label.to_string());
    bar
}

fn stability_name(s: Stability) -> &'static str {
    match s {
        Stability::Stable => "stable",
        Stability::Unstable => "unstable",
        Stability::Neutral => "neutral",
        Stability::Marginal => "marginal",
    }
}

/// The CSV header of the contract, for an arm.
pub fn csv_header(spec: &ArmSpec) -> Vec<String> {
    let mut header = Vec::new();
    header.extend(spec.muscles.iter().map(|m| format!("act_{}_n", m.name)));
    header.extend(spec.joints.iter().map(|j| format!("theta_{}_rad", j.name)));
    for row in &spec.joints {
        for col in &spec.joints {
            header.push(format!("stiffness_{}_{}_nm_per_rad", row.name, col.name));
        }
    }
    header.extend(spec.muscles.iter().map(|m| format!("tension_{}_n", m.name)));
    for flag in [
        "stable",
        "at_limit",
        "slack",
        "steps",
        "converged",
        "stability",
        "kind",
    ] {
        header.push(flag.to_string());
    }
    header
}

/// `v` in the shortest text that reads back to the same value: Rust's shortest round-trip
/// digits, in plain or exponent form, whichever is shorter (`1e-20`, not 22 decimals).
pub fn number(v: Real) -> String {
    let plain = v.to_string();
    let exponent = format!("{v:e}");
    if exponent.len() < plain.len() {
        exponent
    } else {
        plain
    }
}

pub fn csv_row(point: &RestState) -> Vec<String> {
    let mut row: Vec<String> = Vec::new();
    row.extend(point.activations.iter().map(|&v| number(v)));
    row.extend(point.angles_rad.iter().map(|&v| number(v)));
    for r in &point.stiffness.matrix {
        row.extend(r.iter().map(|&v| number(v)));
    }
    row.extend(point.tensions_n.iter().map(|&v| number(v)));
    row.push((point.stability == Stability::Stable).to_string());
    row.push(point.at_limit.iter().any(|&b| b).to_string());
    row.push(point.slack.iter().any(|&b| b).to_string());
    row.push(point.steps.to_string());
    row.push(point.converged.to_string());
    row.push(stability_name(point.stability).to_string());
    row.push(point.kind().name().to_string());
    row
}

/// The build a result came from: version, git commit, build profile and precision.
pub fn build_info() -> Value {
    json!({
        "version": env!("CARGO_PKG_VERSION"),
        "git_commit": env!("RAPIER_MUSCLES_GIT_COMMIT"),
        "profile": env!("RAPIER_MUSCLES_BUILD_PROFILE"),
        "precision": if core::mem::size_of::<Real>() == 8 { "f64" } else { "f32" },
    })
}

/// Where a result came from: the build, the arm with overrides applied (and the overrides as
/// given), how rest states were found, the seed and the command line.
pub fn provenance(
    spec: &ArmSpec,
    overrides: &[String],
    settings: &rapier_muscles::analysis::SweepSettings,
    seed: Option<u64>,
) -> Value {
    json!({
        "build": build_info(),
        "arm": spec,
        "overrides": overrides,
        "method": settings.method.to_string(),
        "criterion": settings.criterion,
        "solver": settings.solver,
        "seed": seed,
        "command": std::env::args().collect::<Vec<_>>(),
    })
}

/// One CSV row per rest state, with the contract's header.
pub fn sweep_csv(spec: &ArmSpec, points: &[RestState]) -> Result<String> {
    let mut writer = csv::Writer::from_writer(Vec::new());
    writer.write_record(csv_header(spec))?;
    for p in points {
        writer.write_record(csv_row(p))?;
    }
    let bytes = writer.into_inner().map_err(|e| anyhow::anyhow!("{e}"))?;
    Ok(String::from_utf8(bytes)?)
}

/// A rest state as one JSON object, keys named like the CSV columns.
pub fn point_record(spec: &ArmSpec, point: &RestState) -> Value {
    let mut map = Map::new();
    for (m, v) in spec.muscles.iter().zip(&point.activations) {
        map.insert(format!("act_{}_n", m.name), json!(v));
    }
    for (j, v) in spec.joints.iter().zip(&point.angles_rad) {
        map.insert(format!("theta_{}_rad", j.name), json!(v));
    }
    for (r, row) in spec.joints.iter().zip(&point.stiffness.matrix) {
        for (c, v) in spec.joints.iter().zip(row) {
            map.insert(
                format!("stiffness_{}_{}_nm_per_rad", r.name, c.name),
                json!(v),
            );
        }
    }
    for (m, v) in spec.muscles.iter().zip(&point.tensions_n) {
        map.insert(format!("tension_{}_n", m.name), json!(v));
    }
    map.insert("stable".into(), json!(point.stability == Stability::Stable));
    map.insert("at_limit".into(), json!(point.at_limit.iter().any(|&b| b)));
    map.insert("slack".into(), json!(point.slack.iter().any(|&b| b)));
    map.insert("steps".into(), json!(point.steps));
    map.insert("converged".into(), json!(point.converged));
    map.insert("stability".into(), json!(stability_name(point.stability)));
    map.insert("kind".into(), json!(point.kind().name()));
    map.insert("one_sided".into(), json!(point.stiffness.one_sided));
    map.insert("eigenvalues".into(), json!(point.eigenvalues));
    Value::Object(map)
}

/// The inverse's answer as JSON, keys like the CSV columns plus `reachable`.
pub fn inverse_record(spec: &ArmSpec, result: &InverseResult) -> Value {
    let mut map = Map::new();
    for (m, v) in spec.muscles.iter().zip(&result.activations) {
        map.insert(format!("act_{}_n", m.name), json!(v));
    }
    for (j, (theta, k)) in spec.joints.iter().zip(&result.reached) {
        map.insert(format!("theta_{}_rad", j.name), json!(theta));
        map.insert(
            format!("stiffness_{}_{}_nm_per_rad", j.name, j.name),
            json!(k),
        );
    }
    for (j, (theta, k)) in spec.joints.iter().zip(&result.goals) {
        map.insert(format!("goal_theta_{}_rad", j.name), json!(theta));
        map.insert(
            format!("goal_stiffness_{}_{}_nm_per_rad", j.name, j.name),
            json!(k),
        );
    }
    map.insert("reachable".into(), json!(result.reachable));
    Value::Object(map)
}

/// The paper's published PPS numbers for one joint: Table I/III row pair and Table II/IV rows.
pub struct PaperJoint {
    pub matrix: [[Real; 3]; 2],
    /// theta mean, theta std, k mean, k std.
    pub eval: [Real; 4],
}

/// The paper's numbers for an arm, if it published any.
pub fn paper_pps(arm: &str) -> Option<Vec<PaperJoint>> {
    match arm {
        "one-dof" => Some(vec![PaperJoint {
            matrix: [[0.530, 0.543, 0.360], [0.521, -0.633, 0.276]],
            eval: [1.18e-2, 8.92e-3, 8.52e-4, 9.76e-4],
        }]),
        "two-dof" => Some(vec![
            PaperJoint {
                matrix: [[0.622, 0.591, 1.597], [0.642, -0.594, 1.826]],
                eval: [1.09e-2, 7.86e-3, 7.26e-4, 8.93e-4],
            },
            PaperJoint {
                matrix: [[0.271, 0.610, -2.893], [0.272, -0.594, -2.898]],
                eval: [6.23e-3, 9.71e-3, 6.81e-3, 2.28e-2],
            },
        ]),
        _ => None,
    }
}

/// `pps.json`: per joint the matrix and evaluation (and the paper's numbers where published).
pub fn pps_json(
    spec: &ArmSpec,
    cal: &Calibration,
    eval: &Evaluation,
    extra: Option<Value>,
) -> Value {
    let paper = paper_pps(&spec.name);
    let joints: Vec<Value> = cal
        .controller
        .joints
        .iter()
        .zip(&eval.joints)
        .enumerate()
        .map(|(i, (joint, e))| {
            let fit = &cal.fits[i];
            let mut value = json!({
                "name": joint.pair.joint,
                "flexor": spec.muscles[joint.pair.flexor].name,
                "extensor": spec.muscles[joint.pair.extensor].name,
                "matrix": joint.matrix,
                "r2": [fit.flexor_r2, fit.extensor_r2],
                "eval": {
                    "theta_err_mean": e.theta_err_mean,
                    "theta_err_std": e.theta_err_std,
                    "k_err_mean": e.k_err_mean,
                    "k_err_std": e.k_err_std,
                    "clamped": e.clamped,
                    "theta_goal_range": e.theta_goal_range,
                    "k_goal_range": e.k_goal_range,
                },
            });
            if let Some(p) = paper.as_ref().and_then(|p| p.get(i)) {
                value["paper"] = json!({
                    "matrix": p.matrix,
                    "eval": {"theta_err_mean": p.eval[0], "theta_err_std": p.eval[1],
                             "k_err_mean": p.eval[2], "k_err_std": p.eval[3]},
                });
            }
            value
        })
        .collect();
    let mut root = json!({
        "arm": spec.name,
        "calibrations": cal.samples.len(),
        "targets": eval.goals.len(),
        "joints": joints,
    });
    if let (Some(Value::Object(extra)), Value::Object(map)) = (extra, &mut root) {
        map.extend(extra);
    }
    root
}
