//! Runs the heaps of one or more configurations: sharded, resumable, two heaps at a time.

use crate::episode::{HeapLabels, HeapSetup, run_heap};
use crate::error::{EvalError, Result};
use crate::manifest::Manifest;
use crate::records::{
    HeapKey, LoadReport, TrialRecord, append_heap, load_checked, load_complete, rewrite,
};
use dispick::Picker;
use dispick::core::Policy;
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

/// What [`merge_checked`] skipped in each folder.
pub type LoadReports = Vec<(PathBuf, LoadReport)>;

/// A policy factory: `make(heap_seed)` builds the fresh policy of one heap (the error is the
/// factory's message, reported as [`EvalError::Policy`]).
pub type MakePolicy<P = Picker> = Box<dyn Fn(u64) -> std::result::Result<P, String> + Send + Sync>;

/// One configuration of an experiment (a variant, an estimator, a parameter cell, a user's
/// policy).
pub struct Config<P = Picker> {
    /// Label written into the records.
    pub label: String,
    /// Builds a fresh policy for a heap from the heap's seed.
    pub make: MakePolicy<P>,
    /// Heap set-up.
    pub setup: HeapSetup,
    /// Grasp attempts wanted (or heaps, when `per_heap`).
    pub trials: usize,
    /// Count `trials` in heaps (rounds) instead of grasp attempts (the VGN protocol).
    pub per_heap: bool,
    /// Base seed of this configuration's heaps.
    pub base_seed: u64,
}

impl<P> Config<P> {
    /// A configuration counting grasp attempts (`trials` of them) on heaps of `base_seed`.
    pub fn new(
        label: impl Into<String>,
        make: impl Fn(u64) -> std::result::Result<P, String> + Send + Sync + 'static,
        setup: HeapSetup,
        trials: usize,
        base_seed: u64,
    ) -> Self {
        Config {
            label: label.into(),
            make: Box::new(make),
            setup,
            trials,
            per_heap: false,
            base_seed,
        }
    }

    /// Counts `trials` in heaps (rounds) instead of grasp attempts.
    pub fn per_heap(mut self) -> Self {
        self.per_heap = true;
        self
    }

    fn units(&self, recs: &[TrialRecord]) -> usize {
        if self.per_heap {
            1
        } else {
            recs.iter().filter(|r| r.is_grasp()).count()
        }
    }
}

/// Which slice of the heaps this process runs.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Shard {
    /// 0-based index.
    pub index: usize,
    /// Number of shards.
    pub count: usize,
}

impl Shard {
    /// The whole run.
    pub const ALL: Shard = Shard { index: 0, count: 1 };

    /// Parses `i/n`.
    pub fn parse(s: &str) -> Result<Shard> {
        let (i, n) = s
            .split_once('/')
            .ok_or_else(|| EvalError::InvalidArgument(format!("--shard {s:?}: expected i/n")))?;
        let index: usize = i
            .trim()
            .parse()
            .map_err(|_| EvalError::InvalidArgument(format!("--shard {s:?}: bad index")))?;
        let count: usize = n
            .trim()
            .parse()
            .map_err(|_| EvalError::InvalidArgument(format!("--shard {s:?}: bad count")))?;
        if count == 0 || index >= count {
            return Err(EvalError::InvalidArgument(format!(
                "--shard {s:?}: need 0 <= i < n"
            )));
        }
        Ok(Shard { index, count })
    }

    /// `--shard` if given, else Slurm array variables, else a Kubernetes Indexed Job's
    /// `JOB_COMPLETION_INDEX` (with the shard count from `--shard-count`/`DISPICK_SHARDS`).
    pub fn from_env(arg: Option<&str>) -> Result<Shard> {
        if let Some(a) = arg {
            return Shard::parse(a);
        }
        let var = |k: &str| std::env::var(k).ok().filter(|v| !v.is_empty());
        if let (Some(i), Some(n)) = (var("SLURM_ARRAY_TASK_ID"), var("SLURM_ARRAY_TASK_COUNT")) {
            return Shard::parse(&format!("{i}/{n}"));
        }
        if let Some(i) = var("JOB_COMPLETION_INDEX") {
            let n = var("DISPICK_SHARDS").ok_or_else(|| {
                EvalError::InvalidArgument(
                    "JOB_COMPLETION_INDEX is set but DISPICK_SHARDS (the number of completions) \
                     is not"
                        .into(),
                )
            })?;
            return Shard::parse(&format!("{i}/{n}"));
        }
        Ok(Shard::ALL)
    }
}

/// Attempts per heap can reach 3 x 20 = 60: a shard runs that many past its share so that the
/// shards together always cover every heap up to the cut of the merged run.
pub const SHARD_MARGIN_ATTEMPTS: usize = 60;

/// Runs every configuration's heaps of this shard, appending to `out/trials.jsonl`.
/// `progress(label, attempts_done, attempts_wanted)` is called after each batch.
#[allow(clippy::too_many_arguments)]
pub fn run<P: Policy + 'static>(
    experiment: &str,
    configs: &[Config<P>],
    shard: Shard,
    out: &Path,
    resume: bool,
    threads: usize,
    mut progress: impl FnMut(&str, usize, usize),
) -> Result<PathBuf> {
    std::fs::create_dir_all(out).map_err(|e| EvalError::io(out, e))?;
    let path = out.join("trials.jsonl");
    let mut done: BTreeMap<HeapKey, Vec<TrialRecord>> = BTreeMap::new();
    if resume {
        done = load_complete(&path)
            .map_err(|e| EvalError::Records(format!("{}: {e}", path.display())))?;
        rewrite(&path, &done)
            .map_err(|e| EvalError::Records(format!("{}: {e}", path.display())))?;
    } else if path.exists() {
        return Err(EvalError::Records(format!(
            "{} exists: pass --resume to continue it or choose another --out",
            path.display()
        )));
    }
    let threads = threads.max(1);
    for cfg in configs {
        let margin = match (shard.count > 1, cfg.per_heap) {
            (false, _) => 0,
            (true, false) => SHARD_MARGIN_ATTEMPTS,
            (true, true) => 1,
        };
        let quota = cfg.trials.div_ceil(shard.count) + margin;
        let base_seed = cfg.base_seed;
        let mut attempts: usize = done
            .iter()
            .filter(|((c, h), _)| c == &cfg.label && (*h as usize) % shard.count == shard.index)
            .map(|(_, rs)| cfg.units(rs))
            .sum();
        let mut heap = shard.index as u64;
        let step = shard.count as u64;
        while attempts < quota {
            // The next `threads` heaps of this shard not yet done.
            let mut batch = Vec::new();
            while batch.len() < threads {
                if !done.contains_key(&(cfg.label.clone(), heap)) {
                    batch.push(heap);
                }
                heap += step;
            }
            let results: Vec<Result<Vec<TrialRecord>>> = std::thread::scope(|s| {
                let handles: Vec<_> = batch
                    .iter()
                    .map(|&h| {
                        s.spawn(move || {
                            let labels = HeapLabels {
                                experiment: experiment.to_string(),
                                config: cfg.label.clone(),
                                base_seed,
                                heap: h,
                            };
                            let mut policy = (cfg.make)(dispick_sim::heap_seed(base_seed, h))
                                .map_err(EvalError::Policy)?;
                            run_heap(&mut policy, &cfg.setup, &labels, |_| {})
                        })
                    })
                    .collect();
                handles
                    .into_iter()
                    .map(|h| {
                        h.join().unwrap_or_else(|_| {
                            Err(EvalError::Run("a heap thread panicked".into()))
                        })
                    })
                    .collect()
            });
            for (h, r) in batch.into_iter().zip(results) {
                let recs = r?;
                append_heap(&path, &recs).map_err(|e| EvalError::io(&path, e))?;
                attempts += cfg.units(&recs);
                done.insert((cfg.label.clone(), h), recs);
            }
            progress(&cfg.label, attempts.min(quota), quota);
        }
    }
    Ok(path)
}

/// The records that make up the first `trials` grasp attempts of `label`: heaps in index order
/// from 0, the last one cut after the `trials`-th attempt. Errors when a heap below the cut is
/// missing (shards that did not cover it). With fewer attempts available, returns all of them
/// when the heaps are contiguous.
pub fn first_attempts(
    heaps: &BTreeMap<HeapKey, Vec<TrialRecord>>,
    label: &str,
    trials: usize,
    per_heap: bool,
) -> Result<Vec<TrialRecord>> {
    let mut out = Vec::new();
    let mut attempts = 0usize;
    for (expect, ((c, h), rs)) in heaps.range((label.to_string(), 0)..).enumerate() {
        let expect = expect as u64;
        if c != label || attempts >= trials {
            break;
        }
        if *h != expect {
            return Err(EvalError::Records(format!(
                "{label}: heap {expect} is missing (have {h}); the shards do not cover the first \
                 {trials} attempts"
            )));
        }
        if per_heap {
            attempts += 1;
            out.extend(rs.iter().cloned());
            continue;
        }
        for r in rs {
            if attempts >= trials {
                break;
            }
            attempts += r.is_grasp() as usize;
            out.push(r.clone());
        }
    }
    Ok(out)
}

/// Reads and merges the `trials.jsonl` of several run folders (complete heaps, deduplicated).
pub fn merge_dirs(dirs: &[PathBuf]) -> Result<BTreeMap<HeapKey, Vec<TrialRecord>>> {
    let mut all = BTreeMap::new();
    for d in dirs {
        let p = d.join("trials.jsonl");
        if !p.exists() {
            return Err(EvalError::Records(format!(
                "{}: no trials.jsonl",
                d.display()
            )));
        }
        let heaps =
            load_complete(&p).map_err(|e| EvalError::Records(format!("{}: {e}", p.display())))?;
        for (k, v) in heaps {
            all.entry(k).or_insert(v);
        }
    }
    Ok(all)
}

/// Reads the `trials.jsonl` of checked shard folders (see [`crate::manifest::check_shards`]) and
/// merges them. Every record must belong to its folder's run: its experiment, a configuration of
/// the manifest with that configuration's base seed, and a heap of the folder's shard. A heap
/// found in two folders is an error. Returns the heaps and what was skipped in each folder.
pub fn merge_checked(
    shards: &[(PathBuf, Manifest)],
) -> Result<(BTreeMap<HeapKey, Vec<TrialRecord>>, LoadReports)> {
    let mut all: BTreeMap<HeapKey, Vec<TrialRecord>> = BTreeMap::new();
    let mut from: BTreeMap<HeapKey, usize> = BTreeMap::new();
    let mut reports = Vec::new();
    for (i, (d, m)) in shards.iter().enumerate() {
        let p = d.join("trials.jsonl");
        if !p.exists() {
            return Err(EvalError::Records(format!(
                "{}: no trials.jsonl",
                d.display()
            )));
        }
        let (heaps, report) = load_checked(&p)?;
        for (k, v) in heaps {
            let r = &v[0];
            let Some(c) = m.config(&r.config) else {
                return Err(EvalError::Records(format!(
                    "{}: heap {} of configuration `{}`, which the manifest does not list",
                    p.display(),
                    r.heap,
                    r.config
                )));
            };
            if r.experiment != m.experiment || r.base_seed != c.base_seed {
                return Err(EvalError::Records(format!(
                    "{}: heap {} of `{}` is from experiment `{}` with base seed {}, not `{}` with {}",
                    p.display(),
                    r.heap,
                    r.config,
                    r.experiment,
                    r.base_seed,
                    m.experiment,
                    c.base_seed
                )));
            }
            if r.heap as usize % m.shard.count != m.shard.index {
                return Err(EvalError::Records(format!(
                    "{}: heap {} does not belong to shard {}/{}",
                    p.display(),
                    r.heap,
                    m.shard.index,
                    m.shard.count
                )));
            }
            if let Some(j) = from.insert(k.clone(), i) {
                return Err(EvalError::Records(format!(
                    "heap {} of `{}` is in both {} and {}",
                    k.1,
                    k.0,
                    shards[j].0.display(),
                    d.display()
                )));
            }
            all.insert(k, v);
        }
        reports.push((d.clone(), report));
    }
    Ok((all, reports))
}
