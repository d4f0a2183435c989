//! An experiment of [`crate::protocols`] end to end: its folder and manifest, the heaps of this
//! shard, and — for a whole run — the summary, `results.md` and plots; the merge of shard folders;
//! the (A, Gcs, count) samples of logged runs for the k regression.

use crate::episode::HeapSetup;
use crate::error::{EvalError, Result};
use crate::manifest::{self, Manifest, MergeRequest};
use crate::protocols::{Experiment, ParamFile, Summary, configs, summarise, write_outputs};
use crate::records;
use crate::runner::{self, Config, LoadReports, Shard};
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

/// What to run: `dispick experiment`'s options, parsed.
#[derive(Clone, Debug)]
pub struct RunSpec {
    /// Which experiment.
    pub experiment: Experiment,
    /// Trials per configuration (grasp attempts; heaps for per-heap protocols).
    pub trials: usize,
    /// Base seed.
    pub seed: u64,
    /// This process's shard.
    pub shard: Shard,
    /// Output folder of the run (a shard writes into `out/shard-i-of-n`).
    pub out: PathBuf,
    /// Continue a killed run in the same folder.
    pub resume: bool,
    /// Heaps simulated at once.
    pub threads: usize,
    /// Heap set-up (resolution, objects per heap, object set); the protocol is the
    /// experiment's.
    pub setup: HeapSetup,
    /// Where `setup.library` came from (`--objects DIR`), for the manifest; `None` for the
    /// built-in library.
    pub objects_source: Option<String>,
    /// The text of the simulator configuration `setup.sim` was read from (`--sim-config`), for
    /// the manifest; `None` for the defaults.
    pub sim_config_text: Option<String>,
    /// Only these configurations (comma-separated labels, as `--only` takes them).
    pub only: Option<String>,
    /// Parameter overrides for the variant-based configurations.
    pub config: Option<ParamFile>,
    /// The command line, written into the summary.
    pub command: String,
}

/// What a run produced.
#[derive(Clone, Debug)]
pub enum RunOutcome {
    /// One shard of a sharded run: its records (merge them with [`merge`]).
    Shard {
        /// The shard's `trials.jsonl`.
        trials_jsonl: PathBuf,
    },
    /// A whole run: its summary (also written into `out`).
    Whole {
        /// The summary.
        summary: Box<Summary>,
        /// The folder holding `trials.jsonl`, `summary.json`, `results.md` and the plots.
        out: PathBuf,
    },
}

/// The configurations of `spec` after `--only`.
fn selected(spec: &RunSpec) -> Result<Vec<Config>> {
    let mut cfgs = configs(
        spec.experiment,
        spec.trials,
        spec.seed,
        &spec.setup,
        spec.config.as_ref(),
    );
    if let Some(only) = &spec.only {
        let keep: Vec<&str> = only.split(',').map(str::trim).collect();
        cfgs.retain(|c| keep.contains(&c.label.as_str()));
        if cfgs.is_empty() {
            return Err(EvalError::InvalidArgument(format!(
                "--only {only:?} matches no configuration"
            )));
        }
    }
    Ok(cfgs)
}

/// Runs an experiment (this shard) and, for a whole run, writes its summary, table and plots.
/// `progress(label, attempts_done, attempts_wanted)` is called after every batch of heaps.
pub fn run_experiment(
    spec: &RunSpec,
    progress: impl FnMut(&str, usize, usize),
) -> Result<RunOutcome> {
    if spec.trials == 0 {
        return Err(EvalError::InvalidArgument(
            "--trials must be at least 1".into(),
        ));
    }
    let cfgs = selected(spec)?;
    let shard = spec.shard;
    let out = if shard.count > 1 {
        spec.out
            .join(format!("shard-{}-of-{}", shard.index, shard.count))
    } else {
        spec.out.clone()
    };
    let mut manifest = Manifest::for_run(
        spec.experiment.name(),
        spec.seed,
        spec.trials,
        spec.setup.resolution,
        &cfgs,
        shard,
    );
    manifest.config = spec.config.as_ref().map(|c| c.text.clone());
    manifest.objects = spec.objects_source.clone();
    manifest.objects_per_heap = spec.setup.objects.map(|(a, b)| [a, b]);
    manifest.sim_config = spec.sim_config_text.clone();
    if !spec.resume && out.join("trials.jsonl").exists() {
        return Err(EvalError::InvalidArgument(format!(
            "{} exists: pass --resume to continue it or choose another --out",
            out.join("trials.jsonl").display()
        )));
    }
    manifest::prepare_run_dir(&out, &manifest, spec.resume)?;
    let path = runner::run(
        spec.experiment.name(),
        &cfgs,
        shard,
        &out,
        spec.resume,
        spec.threads,
        progress,
    )?;
    if shard.count > 1 {
        return Ok(RunOutcome::Shard { trials_jsonl: path });
    }
    let heaps = runner::merge_dirs(std::slice::from_ref(&out))?;
    let summary = summarise(spec.experiment, &cfgs, &heaps, &spec.command)?;
    write_outputs(spec.experiment, &summary, &out)?;
    Ok(RunOutcome::Whole {
        summary: Box::new(summary),
        out,
    })
}

/// Merges shard folders into one run in `out`, after checking that they are the shards of one
/// run of `experiment` (see [`manifest::check_shards`], with the `seed` and `trials` the caller
/// expects, when given) and that every record belongs where it is. Writes the merged
/// `trials.jsonl` (exactly the records of the merged run), the manifest, the summary, table and
/// plots; returns the summary and what was skipped in each folder.
pub fn merge(
    experiment: Experiment,
    dirs: &[PathBuf],
    seed: Option<u64>,
    trials: Option<usize>,
    out: &Path,
    command: &str,
) -> Result<(Summary, LoadReports)> {
    let mut manifests = Vec::new();
    for d in dirs {
        let m = Manifest::read(d)?.ok_or_else(|| {
            EvalError::Records(format!(
                "{}: no {} (a shard folder written by `dispick experiment` has one)",
                d.display(),
                manifest::MANIFEST_FILE
            ))
        })?;
        manifests.push((d.clone(), m));
    }
    let req = MergeRequest {
        experiment: experiment.name(),
        seed,
        trials,
    };
    let run = manifest::check_shards(&manifests, &req)?;
    let (heaps, reports) = runner::merge_checked(&manifests)?;
    let setup = HeapSetup {
        resolution: (run.resolution[0], run.resolution[1]),
        ..Default::default()
    };
    let cfgs: Vec<Config> = configs(experiment, run.trials, run.seed, &setup, None)
        .into_iter()
        .filter(|c| run.config(&c.label).is_some())
        .collect();
    for c in &cfgs {
        let Some(e) = run.config(&c.label) else {
            continue;
        };
        if (e.base_seed, e.trials, e.per_heap) != (c.base_seed, c.trials, c.per_heap) {
            return Err(EvalError::Records(format!(
                "configuration {}: the shards ran it with base seed {} and {} trials, this dispick \
                 would use {} and {}",
                c.label, e.base_seed, e.trials, c.base_seed, c.trials
            )));
        }
    }
    if cfgs.len() != run.configurations.len() {
        return Err(EvalError::Records(format!(
            "the shards ran configurations this dispick's `{}` does not have",
            experiment.name()
        )));
    }
    std::fs::create_dir_all(out).map_err(|e| EvalError::io(out, e))?;
    // Keep exactly the records of the merged run (the first `trials` of each configuration).
    let mut kept = BTreeMap::new();
    for c in &cfgs {
        for r in runner::first_attempts(&heaps, &c.label, c.trials, c.per_heap)? {
            kept.entry((r.config.clone(), r.heap))
                .or_insert_with(Vec::new)
                .push(r);
        }
    }
    records::rewrite(&out.join("trials.jsonl"), &kept).map_err(|e| EvalError::io(out, e))?;
    let mut merged = run.clone();
    merged.merged_from = dirs.iter().map(|d| d.display().to_string()).collect();
    merged.write(out)?;
    let summary = summarise(experiment, &cfgs, &heaps, command)?;
    write_outputs(experiment, &summary, out)?;
    Ok((summary, reports))
}

/// The (A, Gcs, true count) sample of every logged decision that was not `done` (with a global
/// clutter score) in these `trials.jsonl` files, for [`dispick::kestimate::KModel::fit`].
pub fn k_samples(trials: &[PathBuf]) -> Result<Vec<dispick::kestimate::Sample>> {
    let mut samples = Vec::new();
    for p in trials {
        let (heaps, _) = records::load_checked(p)?;
        for r in heaps.values().flatten() {
            if let Some(g) = r.global_clutter
                && r.action != "done"
            {
                samples.push(dispick::kestimate::Sample {
                    area_fraction: r.area_fraction,
                    global_clutter: g,
                    count: r.objects_before as f64,
                });
            }
        }
    }
    Ok(samples)
}
