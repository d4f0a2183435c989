//! Simulated experiments: `dispick experiment`, `dispick merge`, `dispick fit-k` — the options,
//! the files they read and the documents they print; the runs themselves are `dispick-eval`'s.
//!
//! Every trial is appended to `trials.jsonl` as its heap finishes; heap i's seed depends only on
//! (base seed, i), so shards (`--shard i/n`, Slurm arrays, Kubernetes Indexed Jobs) merged with
//! `dispick merge` give the single run's result.

pub use dispick_eval::{
    Experiment, ParamFile, causes, episode, manifest, protocols, records, runner, stats,
};
use dispick_eval::{RunOutcome, RunSpec, Shard};
use std::path::{Path, PathBuf};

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
    /// Heaps simulated at once (1 to 256).
    #[arg(long, default_value_t = 2, value_parser = crate::limits::parse_threads)]
    pub threads: usize,
    /// Camera resolution WxH (at least 64x48, at most 4096x4096 pixels).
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
    /// The object set heaps are drawn from: a folder of URDF files (or OBJ files with an
    /// objects.toml); default the built-in YCB-like library.
    #[arg(long)]
    pub objects: Option<PathBuf>,
    /// Objects per heap, `A..B` inclusive (default: the protocol's, 10..20 for the paper's, 5 for
    /// VGN; singles always one).
    #[arg(long, value_parser = crate::limits::parse_objects_per_heap)]
    pub objects_per_heap: Option<(usize, usize)>,
    /// Simulator settings (TOML with optional `scene`, `pile`, `gripper` and `camera` tables,
    /// the fields of `dispick_sim::SimConfig`): the gripper, the camera (scaled to
    /// `--resolution`), the table and the pile's drop settings. The object count stays the
    /// protocol's (or `--objects-per-heap`).
    #[arg(long)]
    pub sim_config: Option<PathBuf>,
}

/// Runs an experiment (this shard) and, for a whole run, writes its summary, table and plots.
pub fn experiment(a: &ExperimentArgs) -> Result<serde_json::Value, String> {
    let trials = a.trials.unwrap_or(a.experiment.default_trials());
    if trials == 0 {
        return Err("--trials must be at least 1".into());
    }
    let shard = Shard::from_env(a.shard.as_deref()).map_err(|e| e.to_string())?;
    let mut setup = dispick_eval::HeapSetup {
        resolution: crate::limits::parse_resolution(&a.resolution)?,
        objects: a.objects_per_heap,
        ..Default::default()
    };
    if let Some(dir) = &a.objects {
        setup.library = crate::limits::load_objects(dir)?;
    }
    let sim_config_text = match &a.sim_config {
        Some(p) => {
            let (sim, text) = crate::limits::load_sim_config(p)?;
            setup.sim = sim;
            Some(text)
        }
        None => None,
    };
    let config = match &a.config {
        Some(p) => Some(
            ParamFile::parse(
                p.display().to_string(),
                dispick::core::read_text_capped(p, "parameter file").map_err(|e| e.to_string())?,
            )
            .map_err(|e| e.to_string())?,
        ),
        None => None,
    };
    let spec = RunSpec {
        experiment: a.experiment,
        trials,
        seed: a.seed,
        shard,
        out: a
            .out
            .clone()
            .unwrap_or_else(|| PathBuf::from("results").join(a.experiment.name())),
        resume: a.resume,
        threads: a.threads,
        setup,
        objects_source: a.objects.as_ref().map(|d| d.display().to_string()),
        sim_config_text,
        only: a.only.clone(),
        config,
        command: std::env::args().collect::<Vec<_>>().join(" "),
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
    let outcome = dispick_eval::run_experiment(&spec, |label, done, want| {
        bar.set_length(want as u64);
        bar.set_position(done as u64);
        bar.set_message(label.to_string());
    })
    .map_err(|e| e.to_string())?;
    bar.finish_and_clear();
    let wall = t0.elapsed().as_secs_f64();
    match outcome {
        RunOutcome::Shard { trials_jsonl } => Ok(
            serde_json::json!({"experiment": a.experiment.name(), "shard": format!("{}/{}", shard.index, shard.count), "trials_jsonl": trials_jsonl.display().to_string(), "wall_s": wall}),
        ),
        RunOutcome::Whole { summary, out } => {
            let mut v = serde_json::to_value(&summary).map_err(|e| e.to_string())?;
            v["wall_s"] = wall.into();
            v["out"] = out.display().to_string().into();
            Ok(v)
        }
    }
}

/// Arguments of `dispick merge`.
#[derive(clap::Args, Debug, Clone)]
pub struct MergeArgs {
    /// The experiment the shards ran.
    #[arg(value_enum)]
    pub experiment: Experiment,
    /// Shard folders (each with a trials.jsonl and the manifest.json `experiment` wrote).
    #[arg(required = true)]
    pub dirs: Vec<PathBuf>,
    /// Trials per configuration the shards were run with (checked against their manifests).
    #[arg(long)]
    pub trials: Option<usize>,
    /// Base seed the shards were run with (checked against their manifests).
    #[arg(long)]
    pub seed: Option<u64>,
    /// Output folder for the merged trials.jsonl, summary, table and plots (a new folder, or the
    /// output of an earlier merge; never one of the shards).
    #[arg(long)]
    pub out: PathBuf,
}

/// Refuses an `--out` that is a file, one of the inputs, or a folder holding a run that is not
/// an earlier merge output.
fn check_merge_out(out: &Path, dirs: &[PathBuf]) -> Result<(), String> {
    let outs = [("--out", out)];
    let ins: Vec<&Path> = dirs.iter().map(PathBuf::as_path).collect();
    crate::output::check_outputs(&outs, &ins).map_err(|e| e.one_line())?;
    if out.exists() && !out.is_dir() {
        return Err(format!(
            "--out {}: exists and is not a folder",
            out.display()
        ));
    }
    match manifest::Manifest::read(out).map_err(|e| e.to_string())? {
        Some(m) if m.merged_from.is_empty() => Err(format!(
            "--out {}: holds a run of its own (shard {}/{}), not an earlier merge; refusing to \
             overwrite it",
            out.display(),
            m.shard.index,
            m.shard.count
        )),
        None if out.join("trials.jsonl").exists() => Err(format!(
            "--out {}: holds a trials.jsonl that no merge wrote; refusing to overwrite it",
            out.display()
        )),
        _ => Ok(()),
    }
}

/// Merges shard folders into one run, after checking that they are the shards of one run (see
/// [`manifest::check_shards`]) and that every record belongs where it is.
pub fn merge(a: &MergeArgs) -> Result<serde_json::Value, String> {
    for (i, d) in a.dirs.iter().enumerate() {
        if let Some(j) = a.dirs[..i].iter().position(|e| {
            crate::output::check_outputs(&[("dir", d.as_path())], &[e.as_path()]).is_err()
        }) {
            return Err(format!(
                "{} is given twice (also as {})",
                d.display(),
                a.dirs[j].display()
            ));
        }
    }
    check_merge_out(&a.out, &a.dirs)?;
    let command = std::env::args().collect::<Vec<_>>().join(" ");
    let (summary, reports) =
        dispick_eval::merge(a.experiment, &a.dirs, a.seed, a.trials, &a.out, &command)
            .map_err(|e| e.to_string())?;
    let mut v = serde_json::to_value(&summary).map_err(|e| e.to_string())?;
    v["inputs"] = serde_json::to_value(
        reports
            .iter()
            .map(|(d, r)| serde_json::json!({"dir": d.display().to_string(), "skipped": r}))
            .collect::<Vec<_>>(),
    )
    .map_err(|e| e.to_string())?;
    Ok(v)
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
    let samples = dispick_eval::experiment::k_samples(&a.trials).map_err(|e| e.to_string())?;
    let fit = dispick::kestimate::KModel::fit(&samples, a.k_max).map_err(|e| e.to_string())?;
    if let Some(out) = &a.out {
        let ins: Vec<&Path> = a.trials.iter().map(PathBuf::as_path).collect();
        crate::output::check_outputs(&[("--out", out)], &ins).map_err(|e| e.one_line())?;
        crate::output::write_all_or_nothing(&[(out.clone(), fit.model.to_json().into_bytes())])
            .map_err(|e| e.one_line())?;
    }
    serde_json::to_value(&fit).map_err(|e| e.to_string())
}
