//! One line of `trials.jsonl` per executed action, heap-atomic appends and resumption.

use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;
use std::io::{BufRead, Write};
use std::path::Path;

/// One executed action (a grasp attempt, a push, or the end of a heap), as logged.
///
/// Fields added after the first release carry `#[serde(default)]`, so older `trials.jsonl` files
/// still load.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct TrialRecord {
    /// Experiment name (`table`, `k-ablation`, ...).
    pub experiment: String,
    /// Configuration label inside the experiment (a variant name, `naive-10`, `lct0.02-hct0.01`).
    pub config: String,
    /// Protocol: `paper` or `vgn`.
    pub protocol: String,
    /// Base seed of the run.
    pub base_seed: u64,
    /// Heap (round) index.
    pub heap: u64,
    /// Seed of this heap, derived from (base seed, config, heap).
    pub heap_seed: u64,
    /// Objects dropped for this heap.
    pub heap_objects: usize,
    /// Number of actions this heap produced (a heap is complete when all are present).
    pub heap_actions: usize,
    /// Index of the action within the heap.
    pub action_index: usize,
    /// "grasp", "push" or "done".
    pub action: String,
    /// Why the policy chose it.
    pub reason: String,
    /// Objects on the table before the action.
    pub objects_before: usize,
    /// Grasp: at least one object lifted. Push: an object moved.
    pub success: bool,
    /// Grasp: two or more objects lifted.
    pub multi_pick: bool,
    /// Objects lifted.
    pub lifted: usize,
    /// Objects lost (left the workspace) during the action.
    pub lost: usize,
    /// Global clutter score of the frame.
    pub global_clutter: Option<f64>,
    /// Local clutter score of the executed grasp (or of the pushed-from candidate).
    pub local_clutter: Option<f64>,
    /// Object area fraction A.
    pub area_fraction: f64,
    /// k handed to the grasp planner.
    pub k: usize,
    /// Planning time (the decision), milliseconds.
    pub planning_ms: f64,
    /// Robot motion time of the action, seconds.
    pub robot_s: f64,
    /// Simulated physics time of the action, seconds.
    pub sim_s: f64,
    /// Grasp: why it ended as it did, from ground truth (`success`, `multi_pick`,
    /// `descent_collision`, `missed`, `empty_close`, `slipped_lift`, `slipped_hold`, `invalid`).
    #[serde(default)]
    pub cause: Option<String>,
    /// Grasp: what stopped a `descent_collision` — `target`, `neighbour` or `both`.
    #[serde(default)]
    pub contact: Option<String>,
    /// Kind of the object under the grasp centre (or the push origin), from the label image;
    /// `None` on the bare table.
    #[serde(default)]
    pub target: Option<String>,
    /// Executed grasp: GDI, GDI+ and their sum as ranked.
    #[serde(default)]
    pub gdi: Option<f64>,
    /// Executed grasp: GDI+ (centre fill), percent.
    #[serde(default)]
    pub gdi_plus: Option<f64>,
    /// Executed grasp: the commanded opening, metres.
    #[serde(default)]
    pub opening_m: Option<f64>,
    /// Push: objects displaced by more than 5 mm.
    #[serde(default)]
    pub moved: usize,
    /// Push: the target's clearance (distance to its nearest neighbour, m) before the push.
    #[serde(default)]
    pub clearance_before: Option<f64>,
    /// Push: the target's clearance after the push (`None` when the target was lost or alone).
    #[serde(default)]
    pub clearance_after: Option<f64>,
}

impl TrialRecord {
    /// True for a grasp attempt.
    pub fn is_grasp(&self) -> bool {
        self.action == "grasp"
    }
}

/// Appends the records of one finished heap with a single write, so that a killed run leaves at
/// most one incomplete heap, which [`load_complete`] drops.
pub fn append_heap(path: &Path, records: &[TrialRecord]) -> std::io::Result<()> {
    let mut buf = Vec::new();
    for r in records {
        serde_json::to_writer(&mut buf, r).map_err(std::io::Error::other)?;
        buf.push(b'\n');
    }
    let mut f = std::fs::OpenOptions::new()
        .create(true)
        .append(true)
        .open(path)?;
    f.write_all(&buf)?;
    f.sync_data()
}

/// Key of a heap: (config, heap index).
pub type HeapKey = (String, u64);

/// Reads `trials.jsonl`, keeping only complete heaps (all `heap_actions` lines present, once);
/// a torn last line or a partial heap is dropped. Returns the heaps by key.
pub fn load_complete(path: &Path) -> std::io::Result<BTreeMap<HeapKey, Vec<TrialRecord>>> {
    let mut by_heap: BTreeMap<HeapKey, Vec<TrialRecord>> = BTreeMap::new();
    if !path.exists() {
        return Ok(by_heap);
    }
    let f = std::fs::File::open(path)?;
    for line in std::io::BufReader::new(f).lines() {
        let line = line?;
        let Ok(r) = serde_json::from_str::<TrialRecord>(&line) else {
            continue;
        };
        by_heap
            .entry((r.config.clone(), r.heap))
            .or_default()
            .push(r);
    }
    by_heap.retain(|_, rs| {
        rs.sort_by_key(|r| r.action_index);
        rs.dedup_by_key(|r| r.action_index);
        rs.len() == rs[0].heap_actions
    });
    Ok(by_heap)
}

/// Rewrites `path` with exactly these heaps (in key order), atomically.
pub fn rewrite(path: &Path, heaps: &BTreeMap<HeapKey, Vec<TrialRecord>>) -> std::io::Result<()> {
    let tmp = path.with_extension("jsonl.tmp");
    let mut buf = Vec::new();
    for rs in heaps.values() {
        for r in rs {
            serde_json::to_writer(&mut buf, r).map_err(std::io::Error::other)?;
            buf.push(b'\n');
        }
    }
    std::fs::write(&tmp, buf)?;
    std::fs::rename(tmp, path)
}
