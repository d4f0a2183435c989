//! `manifest.json`: what a run folder holds (experiment, configurations, seed, trials, shard,
//! camera resolution, dispick version), written by `dispick experiment` before the first heap and
//! by `dispick merge` beside its output. `merge` checks the manifests of its inputs against each
//! other and against its own arguments, and `--resume` checks the folder's manifest against the
//! command, so shards of different runs are never mixed silently.
//!
//! The manifest describes the run, not the records: it does not depend on the fields of a
//! [`crate::records::TrialRecord`], and unknown fields are ignored when reading, so later versions
//! can add to both.

use crate::error::{EvalError, Result};
use crate::runner::{Config, Shard};
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};

/// File name of the manifest inside a run folder.
pub const MANIFEST_FILE: &str = "manifest.json";

/// Version of the manifest format this build writes and reads.
pub const MANIFEST_FORMAT: u32 = 1;

/// Largest manifest accepted, bytes.
pub const MAX_MANIFEST_BYTES: u64 = 1 << 20;

/// One configuration of the run.
#[derive(Clone, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub struct ConfigEntry {
    /// Label written into the records.
    pub label: String,
    /// Base seed of its heaps.
    pub base_seed: u64,
    /// Trials wanted (grasp attempts, or heaps for a per-heap protocol).
    pub trials: usize,
    /// Trials count heaps instead of grasp attempts.
    pub per_heap: bool,
}

/// Which shard of the run a folder holds.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub struct ShardEntry {
    /// 0-based index.
    pub index: usize,
    /// Number of shards.
    pub count: usize,
}

/// The manifest of a run folder.
#[derive(Clone, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub struct Manifest {
    /// Manifest format ([`MANIFEST_FORMAT`]).
    pub format: u32,
    /// Version of the dispick that wrote the folder.
    pub dispick_version: String,
    /// Experiment name (`table`, `vgn`, ...).
    pub experiment: String,
    /// Base seed of the run (`--seed`).
    pub seed: u64,
    /// Trials per configuration (`--trials`).
    pub trials: usize,
    /// Simulated camera resolution (width, height).
    pub resolution: [u32; 2],
    /// The configurations run, in order.
    pub configurations: Vec<ConfigEntry>,
    /// This folder's shard (0/1 for a whole run or a merge).
    pub shard: ShardEntry,
    /// The text of the `--config` parameter file the run used, if any.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub config: Option<String>,
    /// The object set the heaps were drawn from (`--objects DIR`; `None`: the YCB-like
    /// library).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub objects: Option<String>,
    /// Objects per heap (`--objects-per-heap A..B`; `None`: the protocol's count).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub objects_per_heap: Option<[usize; 2]>,
    /// The text of the `--sim-config` file the run used (scene, gripper, camera, pile), if any.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub sim_config: Option<String>,
    /// For a merge output: the folders merged.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub merged_from: Vec<String>,
}

impl Manifest {
    /// The manifest of a run of `experiment` with these configurations.
    pub fn for_run(
        experiment: &str,
        seed: u64,
        trials: usize,
        resolution: (u32, u32),
        configs: &[Config],
        shard: Shard,
    ) -> Self {
        Manifest {
            format: MANIFEST_FORMAT,
            dispick_version: env!("CARGO_PKG_VERSION").to_string(),
            experiment: experiment.to_string(),
            seed,
            trials,
            resolution: [resolution.0, resolution.1],
            configurations: configs
                .iter()
                .map(|c| ConfigEntry {
                    label: c.label.clone(),
                    base_seed: c.base_seed,
                    trials: c.trials,
                    per_heap: c.per_heap,
                })
                .collect(),
            shard: ShardEntry {
                index: shard.index,
                count: shard.count,
            },
            config: None,
            objects: None,
            objects_per_heap: None,
            sim_config: None,
            merged_from: Vec::new(),
        }
    }

    /// The entry of configuration `label`.
    pub fn config(&self, label: &str) -> Option<&ConfigEntry> {
        self.configurations.iter().find(|c| c.label == label)
    }

    /// Reads `dir/manifest.json`; `Ok(None)` when the folder has none.
    pub fn read(dir: &Path) -> Result<Option<Self>> {
        let p = dir.join(MANIFEST_FILE);
        if !p.exists() {
            return Ok(None);
        }
        let bytes = dispick::core::read_capped(&p, MAX_MANIFEST_BYTES, "manifest")
            .map_err(|e| EvalError::Records(e.to_string()))?;
        let v: serde_json::Value = serde_json::from_slice(&bytes)
            .map_err(|e| EvalError::Records(format!("{}: not JSON: {e}", p.display())))?;
        match v.get("format").and_then(serde_json::Value::as_u64) {
            Some(f) if f == MANIFEST_FORMAT as u64 => {}
            Some(f) => {
                return Err(EvalError::Records(format!(
                    "{}: manifest format {f} is not the {MANIFEST_FORMAT} this dispick reads",
                    p.display()
                )));
            }
            None => {
                return Err(EvalError::Records(format!(
                    "{}: no manifest `format`",
                    p.display()
                )));
            }
        }
        serde_json::from_value(v).map(Some).map_err(|e| {
            EvalError::Records(format!("{}: not a dispick manifest: {e}", p.display()))
        })
    }

    /// Writes `dir/manifest.json` (temporary file + rename).
    pub fn write(&self, dir: &Path) -> Result<()> {
        let p = dir.join(MANIFEST_FILE);
        let mut s =
            serde_json::to_string_pretty(self).map_err(|e| EvalError::Records(e.to_string()))?;
        s.push('\n');
        crate::io::write_atomic(&p, s.as_bytes())
    }

    /// The fields in which `other` describes a different run (empty when it is the same run;
    /// the shard index is not compared).
    pub fn differences(&self, other: &Manifest) -> Vec<String> {
        let mut d = Vec::new();
        let mut cmp = |name: &str, a: String, b: String| {
            if a != b {
                d.push(format!("{name} {a} vs {b}"));
            }
        };
        cmp(
            "experiment",
            self.experiment.clone(),
            other.experiment.clone(),
        );
        cmp("seed", self.seed.to_string(), other.seed.to_string());
        cmp("trials", self.trials.to_string(), other.trials.to_string());
        cmp(
            "resolution",
            format!("{}x{}", self.resolution[0], self.resolution[1]),
            format!("{}x{}", other.resolution[0], other.resolution[1]),
        );
        cmp(
            "shard count",
            self.shard.count.to_string(),
            other.shard.count.to_string(),
        );
        cmp(
            "dispick version",
            self.dispick_version.clone(),
            other.dispick_version.clone(),
        );
        if self.config != other.config {
            d.push("--config parameter files differ".to_string());
        }
        if self.objects != other.objects {
            d.push(format!(
                "object sets {} vs {}",
                self.objects.as_deref().unwrap_or("(built-in)"),
                other.objects.as_deref().unwrap_or("(built-in)")
            ));
        }
        if self.sim_config != other.sim_config {
            d.push("--sim-config files differ".to_string());
        }
        if self.objects_per_heap != other.objects_per_heap {
            d.push(format!(
                "objects per heap {:?} vs {:?}",
                self.objects_per_heap, other.objects_per_heap
            ));
        }
        if self.configurations != other.configurations {
            let labels = |m: &Manifest| {
                m.configurations
                    .iter()
                    .map(|c| format!("{}@{}", c.label, c.base_seed))
                    .collect::<Vec<_>>()
                    .join(",")
            };
            d.push(format!(
                "configurations [{}] vs [{}]",
                labels(self),
                labels(other)
            ));
        }
        d
    }
}

/// Checks a folder about to be (re)used by `dispick experiment`: with `--resume` its manifest (if
/// any) must describe the same run and shard; then writes the manifest.
pub fn prepare_run_dir(dir: &Path, manifest: &Manifest, resume: bool) -> Result<()> {
    if resume && let Some(old) = Manifest::read(dir)? {
        let mut diff = old.differences(manifest);
        if old.shard != manifest.shard {
            diff.push(format!(
                "shard {}/{} vs {}/{}",
                old.shard.index, old.shard.count, manifest.shard.index, manifest.shard.count
            ));
        }
        if !diff.is_empty() {
            return Err(EvalError::Records(format!(
                "{}: --resume of a different run ({}); choose another --out",
                dir.join(MANIFEST_FILE).display(),
                diff.join("; ")
            )));
        }
    }
    std::fs::create_dir_all(dir)
        .map_err(|e| EvalError::Records(format!("{}: {e}", dir.display())))?;
    manifest.write(dir)
}

/// What `dispick merge` was asked for.
#[derive(Clone, Debug)]
pub struct MergeRequest<'a> {
    /// Experiment name of the command line.
    pub experiment: &'a str,
    /// `--seed`, when given.
    pub seed: Option<u64>,
    /// `--trials`, when given.
    pub trials: Option<usize>,
}

/// Checks the manifests of merge inputs: same run (experiment, seed, trials, resolution,
/// configurations, shard count, version), matching the request, each shard exactly once and
/// every shard present. Returns the common manifest (of shard 0).
pub fn check_shards(inputs: &[(PathBuf, Manifest)], req: &MergeRequest) -> Result<Manifest> {
    let Some((first_dir, first)) = inputs.first() else {
        return Err(EvalError::Records("no shard folder given".into()));
    };
    for (dir, m) in inputs {
        let at = dir.join(MANIFEST_FILE);
        if m.experiment != req.experiment {
            return Err(EvalError::Records(format!(
                "{}: the folder holds a `{}` run, not `{}`",
                at.display(),
                m.experiment,
                req.experiment
            )));
        }
        if let Some(s) = req.seed
            && s != m.seed
        {
            return Err(EvalError::Records(format!(
                "{}: the shard was run with --seed {}, not {s}",
                at.display(),
                m.seed
            )));
        }
        if let Some(t) = req.trials
            && t != m.trials
        {
            return Err(EvalError::Records(format!(
                "{}: the shard was run with --trials {}, not {t}",
                at.display(),
                m.trials
            )));
        }
        let diff = first.differences(m);
        if !diff.is_empty() {
            return Err(EvalError::Records(format!(
                "{} and {} are shards of different runs: {}",
                first_dir.display(),
                dir.display(),
                diff.join("; ")
            )));
        }
    }
    let count = first.shard.count;
    let mut have: Vec<Option<&Path>> = vec![None; count];
    for (dir, m) in inputs {
        let i = m.shard.index;
        if i >= count {
            return Err(EvalError::Records(format!(
                "{}: shard index {i} is not below the count {count}",
                dir.join(MANIFEST_FILE).display()
            )));
        }
        if let Some(other) = have[i] {
            return Err(EvalError::Records(format!(
                "{} and {} both hold shard {i}/{count}",
                other.display(),
                dir.display()
            )));
        }
        have[i] = Some(dir);
    }
    let missing: Vec<String> = have
        .iter()
        .enumerate()
        .filter(|(_, d)| d.is_none())
        .map(|(i, _)| format!("{i}/{count}"))
        .collect();
    if !missing.is_empty() {
        return Err(EvalError::Records(format!(
            "shard {} not given",
            missing.join(", ")
        )));
    }
    let mut common = first.clone();
    common.shard = ShardEntry { index: 0, count: 1 };
    Ok(common)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn m(index: usize, count: usize, seed: u64) -> Manifest {
        Manifest {
            format: MANIFEST_FORMAT,
            dispick_version: "0.1.0".into(),
            experiment: "table".into(),
            seed,
            trials: 10,
            resolution: [640, 480],
            configurations: vec![ConfigEntry {
                label: "baseline".into(),
                base_seed: seed,
                trials: 10,
                per_heap: false,
            }],
            shard: ShardEntry { index, count },
            config: None,
            objects: None,
            objects_per_heap: None,
            sim_config: None,
            merged_from: Vec::new(),
        }
    }

    fn req(seed: Option<u64>) -> MergeRequest<'static> {
        MergeRequest {
            experiment: "table",
            seed,
            trials: None,
        }
    }

    #[test]
    fn shards_must_be_one_run_each_once() {
        let d = |s: &str| PathBuf::from(s);
        let ok = vec![(d("a"), m(0, 2, 11)), (d("b"), m(1, 2, 11))];
        assert_eq!(check_shards(&ok, &req(None)).unwrap().seed, 11);
        let e = check_shards(&ok, &req(Some(12))).unwrap_err();
        assert!(e.to_string().contains("--seed 11, not 12"), "{e}");
        let vgn = MergeRequest {
            experiment: "vgn",
            ..req(None)
        };
        assert!(
            check_shards(&ok, &vgn)
                .unwrap_err()
                .to_string()
                .contains("not `vgn`")
        );
        let twice = vec![(d("a"), m(0, 2, 11)), (d("a2"), m(0, 2, 11))];
        assert!(
            check_shards(&twice, &req(None))
                .unwrap_err()
                .to_string()
                .contains("both hold shard 0/2")
        );
        let missing = vec![(d("a"), m(0, 3, 11)), (d("b"), m(1, 3, 11))];
        assert!(
            check_shards(&missing, &req(None))
                .unwrap_err()
                .to_string()
                .contains("shard 2/3 not given")
        );
        let mixed = vec![(d("a"), m(0, 2, 11)), (d("b"), m(1, 2, 12))];
        assert!(
            check_shards(&mixed, &req(None))
                .unwrap_err()
                .to_string()
                .contains("seed 11 vs 12")
        );
    }

    #[test]
    fn unknown_fields_are_ignored_and_formats_checked() {
        let dir = std::env::temp_dir().join(format!("dispick-manifest-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let mut v = serde_json::to_value(m(0, 1, 3)).unwrap();
        v["added_later"] = serde_json::json!({"x": 1});
        std::fs::write(dir.join(MANIFEST_FILE), v.to_string()).unwrap();
        assert_eq!(Manifest::read(&dir).unwrap().unwrap().seed, 3);
        v["format"] = 2.into();
        std::fs::write(dir.join(MANIFEST_FILE), v.to_string()).unwrap();
        assert!(
            Manifest::read(&dir)
                .unwrap_err()
                .to_string()
                .contains("format 2")
        );
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
