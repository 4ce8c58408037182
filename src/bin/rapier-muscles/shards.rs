//! Sweeps written as they run, split into shards and merged: `sweep [--shard I/N] [--resume]`
//! and `merge`.
//!
//! A sweep (or shard) streams its rows into its CSV in chunks, so memory stays bounded for any
//! number of points, and writes a sidecar JSON next to it: the sweep's identity (format,
//! version, arm with overrides applied, points, method and its settings) plus which shard it is
//! how many rows it holds and the SHA-256 of its CSV. `merge` joins the shards of one sweep, in order, into a
//! `sweep.csv` byte-identical to the unsharded run's, and refuses shards of different sweeps,
//! missing or doubled shards, and files truncated or changed since they were written.

use crate::budget;
use crate::content_hash::{HashingReader, HashingWriter};
use crate::output::{csv_header, csv_row, progress, OutputDir};
use anyhow::{bail, Context, Result};
use rapier_muscles::analysis::{
    count_kinds, max_activations, run_sweep, shard_range, RestKind, SweepPlan, SweepSettings,
};
use rapier_muscles::arm::ArmSpec;
use serde_json::{json, Map, Value};
use std::io::{BufRead, BufReader, BufWriter, Write};
use std::path::{Path, PathBuf};

/// Points run and written per chunk: bounds the rows held in memory.
const CHUNK_POINTS: usize = 1024;

/// One sweep run: an arm, its points, how each comes to rest, and the shard to compute.
pub struct SweepJob<'a> {
    pub spec: &'a ArmSpec,
    /// The `--set` overrides as given (already applied to `spec`).
    pub overrides: &'a [String],
    pub plan: SweepPlan,
    pub settings: SweepSettings,
    /// `(index, count)`, 1-based; `None` for the whole sweep.
    pub shard: Option<(usize, usize)>,
}

/// What a finished (or resumed) run wrote.
pub struct Written {
    pub csv: PathBuf,
    pub rows: usize,
    pub converged: usize,
    /// Rows per kind (`rest`, `at_limit`, ...; see `RestKind`).
    pub kinds: Map<String, Value>,
    /// The output was already complete (`--resume`) and was left alone.
    pub resumed: bool,
}

impl SweepJob<'_> {
    /// The sweep's identity: equal for every shard of one sweep, and nothing else.
    fn identity(&self, total: usize) -> Result<Value> {
        Ok(json!({
            "format": "rapier-muscles sweep 1",
            "build": crate::output::build_info(),
            "arm": serde_json::to_value(self.spec)?,
            "overrides": self.overrides,
            "plan": serde_json::to_value(self.plan)?,
            "points": total,
            "method": self.settings.method.to_string(),
            "criterion": serde_json::to_value(self.settings.criterion)?,
            "solver": serde_json::to_value(self.settings.solver)?,
        }))
    }

    fn file_stem(&self) -> String {
        match self.shard {
            Some((index, count)) => format!("sweep-shard-{index}-of-{count}"),
            None => "sweep".to_string(),
        }
    }

    /// Runs the job into `dir` (`sweep.csv` or `sweep-shard-I-of-N.csv`, each with its `.json`).
    pub fn run(&self, dir: &Path, resume: bool, long: bool) -> Result<Written> {
        let muscles = self.spec.muscles.len();
        let total = self.plan.len(muscles)?;
        let (index, count) = self.shard.unwrap_or((1, 1));
        let range = shard_range(total, index, count)?;
        let identity = self.identity(total)?;
        let shard = json!({"index": index, "count": count, "first_point": range.start,
            "points": range.len()});
        let stem = self.file_stem();
        let (csv_name, json_name) = (format!("{stem}.csv"), format!("{stem}.json"));
        if resume {
            if let Some(done) = complete_output(dir, &json_name, &identity, &shard)? {
                return Ok(done);
            }
        }
        self.check_run_time(range.len(), long)?;
        let out = OutputDir::create(dir)?;
        let staged = out.staged_path(&csv_name);
        let file = std::fs::File::create(&staged)
            .with_context(|| format!("cannot write {}", staged.display()))?;
        let cannot_write = || format!("cannot write {}", staged.display());
        let mut writer = csv::Writer::from_writer(HashingWriter::new(BufWriter::new(file)));
        writer
            .write_record(csv_header(self.spec))
            .with_context(cannot_write)?;
        let max = max_activations(self.spec);
        let bar = progress(range.len() as u64, &stem);
        let mut converged = 0;
        let mut kinds = vec![0usize; RestKind::ALL.len()];
        for start in range.clone().step_by(CHUNK_POINTS) {
            let chunk = start..(start + CHUNK_POINTS).min(range.end);
            let points = self.plan.points(&max, chunk)?;
            let done_before = start - range.start;
            let report = |done: usize| bar.set_position((done_before + done) as u64);
            let results = run_sweep(self.spec, &points, &self.settings, Some(&report))?;
            for point in &results {
                writer
                    .write_record(csv_row(point))
                    .with_context(cannot_write)?;
            }
            converged += results.iter().filter(|p| p.converged).count();
            for (total, (_, count)) in kinds.iter_mut().zip(count_kinds(&results)) {
                *total += count;
            }
        }
        bar.finish_and_clear();
        let (mut file, csv_sha256) = writer
            .into_inner()
            .map_err(|e| anyhow::anyhow!("cannot write {}: {}", staged.display(), e.error()))?
            .finish();
        file.flush()
            .with_context(|| format!("cannot write {}", staged.display()))?;
        let kinds: Map<String, Value> = RestKind::ALL
            .iter()
            .zip(kinds)
            .map(|(kind, count)| (kind.name().to_string(), json!(count)))
            .collect();
        let sidecar = json!({
            "sweep": identity, "shard": shard, "rows": range.len(), "converged": converged,
            "kinds": kinds, "csv": csv_name, "csv_sha256": csv_sha256,
            "command": std::env::args().collect::<Vec<_>>(),
        });
        out.write_text(&json_name, &serde_json::to_string_pretty(&sidecar)?)?;
        out.commit()?;
        Ok(Written {
            csv: dir.join(csv_name),
            rows: range.len(),
            converged,
            kinds,
            resumed: false,
        })
    }

    /// Refuses a run estimated to take longer than a day, unless `long`.
    fn check_run_time(&self, points: usize, long: bool) -> Result<()> {
        let cost = budget::Cost {
            bytes: CHUNK_POINTS as f64
                * budget::rest_state_bytes(self.spec.muscles.len(), self.spec.joints.len()),
            secs: points as f64 * budget::seconds_per_point(self.settings.method),
        };
        budget::check(
            &format!("{points} points"),
            &cost,
            budget::threads(self.settings.threads),
            long,
            "split the sweep with --shard I/N (and `merge`)",
        )
    }
}

/// The output named by `json_name` in `dir`, if it is complete and of this sweep and shard.
fn complete_output(
    dir: &Path,
    json_name: &str,
    identity: &Value,
    shard: &Value,
) -> Result<Option<Written>> {
    let Ok(text) = std::fs::read_to_string(dir.join(json_name)) else {
        return Ok(None);
    };
    let Ok(sidecar) = serde_json::from_str::<Value>(&text) else {
        return Ok(None);
    };
    if sidecar["sweep"] != *identity || sidecar["shard"] != *shard {
        bail!(
            "{} holds a different sweep (arm, points, method or build): choose another \
             folder, or remove it to start again",
            dir.join(json_name).display()
        );
    }
    let csv = dir.join(sidecar["csv"].as_str().unwrap_or_default());
    let rows = sidecar["rows"].as_u64().unwrap_or(u64::MAX) as usize;
    let recorded = sidecar["csv_sha256"].as_str().map(str::to_string);
    if read_rows(&csv).ok() != Some((rows, recorded.unwrap_or_default())) {
        return Ok(None);
    }
    Ok(Some(Written {
        csv,
        rows,
        converged: sidecar["converged"].as_u64().unwrap_or(0) as usize,
        kinds: sidecar["kinds"].as_object().cloned().unwrap_or_default(),
        resumed: true,
    }))
}

/// The data rows of a CSV file (lines after the header) and the SHA-256 of its bytes.
fn read_rows(path: &Path) -> Result<(usize, String)> {
    let file =
        std::fs::File::open(path).with_context(|| format!("cannot read {}", path.display()))?;
    let mut reader = BufReader::new(HashingReader::new(file));
    let lines = (&mut reader)
        .split(b'\n')
        .try_fold(0usize, |n, line| line.map(|_| n + 1));
    let lines = lines.with_context(|| format!("cannot read {}", path.display()))?;
    Ok((lines.saturating_sub(1), reader.into_inner().digest()))
}

/// One shard's sidecar as `merge` reads it.
struct ShardFile {
    index: usize,
    count: usize,
    rows: usize,
    converged: usize,
    kinds: Map<String, Value>,
    identity: Value,
    csv: PathBuf,
    /// The SHA-256 of the CSV as written (`None` from a version that recorded none).
    csv_sha256: Option<String>,
}

impl ShardFile {
    fn read(json_path: &Path) -> Result<Self> {
        let text = std::fs::read_to_string(json_path)
            .with_context(|| format!("cannot read {}", json_path.display()))?;
        let sidecar: Value = serde_json::from_str(&text)
            .with_context(|| format!("{} is not a shard's JSON", json_path.display()))?;
        let number = |v: &Value, what: &str| {
            v.as_u64().map(|n| n as usize).with_context(|| {
                format!(
                    "{}: `{what}` missing: not a shard's JSON",
                    json_path.display()
                )
            })
        };
        let csv_name = sidecar["csv"]
            .as_str()
            .with_context(|| format!("{}: no `csv`", json_path.display()))?;
        Ok(Self {
            index: number(&sidecar["shard"]["index"], "shard.index")?,
            count: number(&sidecar["shard"]["count"], "shard.count")?,
            rows: number(&sidecar["rows"], "rows")?,
            converged: number(&sidecar["converged"], "converged")?,
            kinds: sidecar["kinds"].as_object().cloned().unwrap_or_default(),
            identity: sidecar["sweep"].clone(),
            csv: json_path.with_file_name(csv_name),
            csv_sha256: sidecar["csv_sha256"].as_str().map(str::to_string),
        })
    }
}

/// The shard sidecars among `inputs`: folders (every `sweep-shard-*.json` in them), shard JSON
/// files, or shard CSV files (their JSON next to them).
fn shard_sidecars(inputs: &[PathBuf]) -> Result<Vec<PathBuf>> {
    let mut found = Vec::new();
    for input in inputs {
        if input.is_dir() {
            let entries = std::fs::read_dir(input)
                .with_context(|| format!("cannot read the folder {}", input.display()))?;
            for entry in entries.flatten() {
                let name = entry.file_name().to_string_lossy().to_string();
                if name.starts_with("sweep-shard-") && name.ends_with(".json") {
                    found.push(entry.path());
                }
            }
        } else if input.exists() {
            found.push(input.with_extension("json"));
        } else {
            bail!("file not found: {}", input.display());
        }
    }
    found.sort();
    found.dedup();
    if found.is_empty() {
        bail!("no shard files (sweep-shard-I-of-N.json) among the inputs");
    }
    Ok(found)
}

/// Joins the shards among `inputs` into `dir/sweep.csv` (and its `sweep.json`).
pub fn merge(inputs: &[PathBuf], dir: &Path) -> Result<Written> {
    let mut shards = shard_sidecars(inputs)?
        .iter()
        .map(|path| ShardFile::read(path))
        .collect::<Result<Vec<_>>>()?;
    shards.sort_by_key(|s| s.index);
    let first = &shards[0];
    let count = first.count;
    for shard in &shards {
        if shard.identity != first.identity || shard.count != count {
            bail!(
                "{} is a shard of another sweep (arm, points, method, build or shard count \
                 differ from {})",
                shard.csv.display(),
                first.csv.display()
            );
        }
    }
    let present: Vec<usize> = shards.iter().map(|s| s.index).collect();
    if let Some(double) = present.windows(2).find(|w| w[0] == w[1]) {
        bail!("shard {}/{count} is given twice", double[0]);
    }
    let missing: Vec<String> = (1..=count)
        .filter(|i| !present.contains(i))
        .map(|i| format!("{i}/{count}"))
        .collect();
    if !missing.is_empty() {
        bail!(
            "shard(s) {} missing: run `sweep ... --shard I/N` for each (with --resume to keep the \
             others)",
            missing.join(", ")
        );
    }
    let out = OutputDir::create(dir)?;
    let staged = out.staged_path("sweep.csv");
    let file = std::fs::File::create(&staged)
        .with_context(|| format!("cannot write {}", staged.display()))?;
    let mut writer = HashingWriter::new(BufWriter::new(file));
    let mut header: Option<String> = None;
    for shard in &shards {
        append_rows(shard, &mut header, &mut writer, &staged)?;
    }
    let (mut file, csv_sha256) = writer.finish();
    file.flush()
        .with_context(|| format!("cannot write {}", staged.display()))?;
    let rows: usize = shards.iter().map(|s| s.rows).sum();
    let converged: usize = shards.iter().map(|s| s.converged).sum();
    let mut kinds = Map::new();
    for kind in RestKind::ALL {
        let total: u64 = shards
            .iter()
            .map(|s| {
                s.kinds
                    .get(kind.name())
                    .and_then(Value::as_u64)
                    .unwrap_or(0)
            })
            .sum();
        kinds.insert(kind.name().to_string(), json!(total));
    }
    let sidecar = json!({
        "sweep": first.identity, "shards": count, "rows": rows, "converged": converged,
        "kinds": kinds, "csv": "sweep.csv", "csv_sha256": csv_sha256,
        "command": std::env::args().collect::<Vec<_>>(),
    });
    out.write_text("sweep.json", &serde_json::to_string_pretty(&sidecar)?)?;
    out.commit()?;
    Ok(Written {
        csv: dir.join("sweep.csv"),
        rows,
        converged,
        kinds,
        resumed: false,
    })
}

/// Copies a shard's rows (and, for the first, its header) to `writer` (the file `target`),
/// checking its header, row count and content hash.
fn append_rows(
    shard: &ShardFile,
    header: &mut Option<String>,
    writer: &mut impl Write,
    target: &Path,
) -> Result<()> {
    let path = &shard.csv;
    let (index, count) = (shard.index, shard.count);
    let again = format!("run it again (`sweep ... --shard {index}/{count}`)");
    let file = std::fs::File::open(path).with_context(|| {
        format!(
            "shard {index}/{count}: cannot read {}: {again}",
            path.display()
        )
    })?;
    let Some(recorded) = &shard.csv_sha256 else {
        bail!(
            "shard {index}/{count}: {} records no content hash (`csv_sha256`; written by an \
             older version): {again}",
            path.display()
        );
    };
    let cannot_read = || format!("cannot read {}", path.display());
    let cannot_write = || format!("cannot write {}", target.display());
    let mut reader = BufReader::new(HashingReader::new(file));
    let mut lines = (&mut reader).split(b'\n');
    let first = lines
        .next()
        .transpose()
        .with_context(cannot_read)?
        .with_context(|| format!("{} is empty", path.display()))?;
    let first = String::from_utf8_lossy(&first).to_string();
    match header {
        Some(h) if *h != first => {
            bail!("{} has another header than the first shard", path.display())
        }
        Some(_) => {}
        None => {
            writer
                .write_all(format!("{first}\n").as_bytes())
                .with_context(cannot_write)?;
            *header = Some(first);
        }
    }
    let mut rows = 0;
    for line in lines {
        let mut line = line.with_context(cannot_read)?;
        line.push(b'\n');
        writer.write_all(&line).with_context(cannot_write)?;
        rows += 1;
    }
    if reader.into_inner().digest() != *recorded {
        bail!(
            "shard {index}/{count}: {} is not the file its JSON describes (its SHA-256 \
             differs: changed or damaged since it was written): {again}",
            path.display()
        );
    }
    if rows != shard.rows {
        bail!(
            "shard {index}/{count}: {} has {rows} rows, its JSON says {}: {again}",
            path.display(),
            shard.rows
        );
    }
    Ok(())
}
