//! Simulated experiments: `dispick demo`, `dispick experiment`, `dispick merge`, `dispick fit-k`.
//!
//! Every trial is appended to `trials.jsonl` as its heap finishes; heap i's seed depends only on
//! (base seed, i), so shards (`--shard i/n`, Slurm arrays, Kubernetes Indexed Jobs) merged with
//! `dispick merge` give the single run's result.

pub mod causes;
pub mod demo;
pub mod episode;
pub mod plots;
pub mod protocols;
pub mod records;
pub mod runner;
pub mod stats;

use protocols::{Experiment, configs, summarise, write_outputs};
use runner::Shard;
use std::path::PathBuf;

/// Arguments of `dispick experiment`.
#[derive(clap::Args, Debug, Clone)]
pub struct ExperimentArgs {
    /// Which experiment.
    #[arg(value_enum)]
    pub experiment: Experiment,
    /// Trials per configuration (grasp attempts; rounds per seed for `vgn`).
    #[arg(long)]
    pub trials: Option<usize>,
    /// Base seed.
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    /// This process's shard `i/n` (default: Slurm or Kubernetes variables, else the whole run).
    #[arg(long)]
    pub shard: Option<String>,
    /// Output folder (default `results/<experiment>`).
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Continue a killed run in the same folder.
    #[arg(long)]
    pub resume: bool,
    /// Heaps simulated at once.
    #[arg(long, default_value_t = 2)]
    pub threads: usize,
    /// Camera resolution WxH.
    #[arg(long, default_value = "640x480")]
    pub resolution: String,
    /// Only these configurations (comma-separated labels).
    #[arg(long)]
    pub only: Option<String>,
    /// Hide the progress bar.
    #[arg(long)]
    pub quiet: bool,
    /// Parameter overrides (`params.toml`, as `dispick plan --config` reads it) applied to every
    /// variant of the table, clutter-effect and vgn experiments.
    #[arg(long)]
    pub config: Option<PathBuf>,
}

fn parse_resolution(s: &str) -> Result<(u32, u32), String> {
    let (w, h) = s
        .split_once('x')
        .ok_or_else(|| format!("--resolution {s:?}: expected WxH"))?;
    let w: u32 = w
        .parse()
        .map_err(|_| format!("--resolution {s:?}: bad width"))?;
    let h: u32 = h
        .parse()
        .map_err(|_| format!("--resolution {s:?}: bad height"))?;
    if w < 64 || h < 48 {
        return Err(format!("--resolution {s:?}: at least 64x48"));
    }
    Ok((w, h))
}

/// Runs an experiment (this shard) and, for a whole run, writes its summary, table and plots.
pub fn experiment(a: &ExperimentArgs) -> Result<serde_json::Value, String> {
    let trials = a.trials.unwrap_or(a.experiment.default_trials());
    if trials == 0 {
        return Err("--trials must be at least 1".into());
    }
    let shard = Shard::from_env(a.shard.as_deref())?;
    let setup = episode::HeapSetup {
        resolution: parse_resolution(&a.resolution)?,
        ..Default::default()
    };
    let mut cfgs = configs(a.experiment, trials, a.seed, &setup, a.config.as_deref());
    if let Some(only) = &a.only {
        let keep: Vec<&str> = only.split(',').map(str::trim).collect();
        cfgs.retain(|c| keep.contains(&c.label.as_str()));
        if cfgs.is_empty() {
            return Err(format!("--only {only:?} matches no configuration"));
        }
    }
    let out = a
        .out
        .clone()
        .unwrap_or_else(|| PathBuf::from("results").join(a.experiment.name()));
    let out = if shard.count > 1 {
        out.join(format!("shard-{}-of-{}", shard.index, shard.count))
    } else {
        out
    };
    let bar = if a.quiet {
        indicatif::ProgressBar::hidden()
    } else {
        indicatif::ProgressBar::new(0)
    };
    bar.set_style(
        indicatif::ProgressStyle::with_template("{msg} {bar:30} {pos}/{len} [{elapsed}]")
            .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar()),
    );
    let t0 = std::time::Instant::now();
    let path = runner::run(
        a.experiment.name(),
        &cfgs,
        shard,
        &out,
        a.resume,
        a.threads,
        |label, done, want| {
            bar.set_length(want as u64);
            bar.set_position(done as u64);
            bar.set_message(label.to_string());
        },
    )?;
    bar.finish_and_clear();
    let wall = t0.elapsed().as_secs_f64();
    let command = std::env::args().collect::<Vec<_>>().join(" ");
    if shard.count > 1 {
        return Ok(
            serde_json::json!({"experiment": a.experiment.name(), "shard": format!("{}/{}", shard.index, shard.count), "trials_jsonl": path.display().to_string(), "wall_s": wall}),
        );
    }
    let heaps = runner::merge_dirs(std::slice::from_ref(&out))?;
    let summary = summarise(a.experiment, &cfgs, &heaps, &command)?;
    write_outputs(a.experiment, &summary, &out)?;
    let mut v = serde_json::to_value(&summary).map_err(|e| e.to_string())?;
    v["wall_s"] = wall.into();
    v["out"] = out.display().to_string().into();
    Ok(v)
}

/// Arguments of `dispick merge`.
#[derive(clap::Args, Debug, Clone)]
pub struct MergeArgs {
    /// The experiment the shards ran.
    #[arg(value_enum)]
    pub experiment: Experiment,
    /// Shard folders (each with a trials.jsonl).
    #[arg(required = true)]
    pub dirs: Vec<PathBuf>,
    /// Trials per configuration the shards were run with.
    #[arg(long)]
    pub trials: Option<usize>,
    /// Base seed the shards were run with.
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    /// Output folder for the merged trials.jsonl, summary, table and plots.
    #[arg(long)]
    pub out: PathBuf,
}

/// Merges shard folders into one run.
pub fn merge(a: &MergeArgs) -> Result<serde_json::Value, String> {
    let trials = a.trials.unwrap_or(a.experiment.default_trials());
    let heaps = runner::merge_dirs(&a.dirs)?;
    let cfgs: Vec<runner::Config> =
        configs(a.experiment, trials, a.seed, &Default::default(), None)
            .into_iter()
            .filter(|c| heaps.keys().any(|(l, _)| l == &c.label))
            .collect();
    std::fs::create_dir_all(&a.out).map_err(|e| format!("{}: {e}", a.out.display()))?;
    // Keep exactly the records of the merged run (the first `trials` of each configuration).
    let mut kept = std::collections::BTreeMap::new();
    for c in &cfgs {
        for r in runner::first_attempts(&heaps, &c.label, c.trials, c.per_heap)? {
            kept.entry((r.config.clone(), r.heap))
                .or_insert_with(Vec::new)
                .push(r);
        }
    }
    records::rewrite(&a.out.join("trials.jsonl"), &kept).map_err(|e| e.to_string())?;
    let command = std::env::args().collect::<Vec<_>>().join(" ");
    let summary = summarise(a.experiment, &cfgs, &heaps, &command)?;
    write_outputs(a.experiment, &summary, &a.out)?;
    serde_json::to_value(&summary).map_err(|e| e.to_string())
}

/// Arguments of `dispick fit-k`.
#[derive(clap::Args, Debug, Clone)]
pub struct FitKArgs {
    /// trials.jsonl files (every logged action with its A, global clutter and true object count).
    #[arg(required = true)]
    pub trials: Vec<PathBuf>,
    /// Largest k the model may return.
    #[arg(long, default_value_t = 30)]
    pub k_max: usize,
    /// Write the fitted model (JSON) here.
    #[arg(long)]
    pub out: Option<PathBuf>,
}

/// Fits k = b0 + b1 A + b2 Gcs on logged (A, Gcs, true count) triples.
pub fn fit_k(a: &FitKArgs) -> Result<serde_json::Value, String> {
    let mut samples = Vec::new();
    for p in &a.trials {
        let heaps = records::load_complete(p).map_err(|e| format!("{}: {e}", p.display()))?;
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
    let fit = dispick::kestimate::KModel::fit(&samples, a.k_max).map_err(|e| e.to_string())?;
    if let Some(out) = &a.out {
        fit.model.save(out).map_err(|e| e.to_string())?;
    }
    serde_json::to_value(&fit).map_err(|e| e.to_string())
}
