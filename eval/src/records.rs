//! One line of `trials.jsonl` per executed action, heap-atomic appends and resumption.

use crate::error::{EvalError, Result};
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;
use std::io::{BufRead, Read, Write};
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
    /// Grasp: the kinds of the objects lifted (two or more in a multi-pick: which objects came
    /// up together), from ground truth.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub lifted_kinds: Vec<String>,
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
    /// Executed grasp: how far below the surface the planner sent the fingertips (m; `None` =
    /// the gripper's default).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub grasp_depth_m: Option<f64>,
    /// Executed grasp: the share of the surface between the plates on a second
    /// depth-connected segment, when the planner measured it
    /// ([`dispick::core::GraspCandidate::second_object_share`]).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub second_object_share: Option<f64>,
    /// Executed grasp: its centre in the frame the policy saw, pixels (u, v) — where in the
    /// view grasps fail (near the workspace's edge, say).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub centre_px: Option<[f64; 2]>,
    /// Executed grasp: the closing axis's angle in the image, degrees in [0, 180).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub angle_deg: Option<f64>,
    /// Executed grasp, from ground truth: where the target's centre of mass lies against the
    /// grasp in the table plane, metres — `[across, along]`: its distance from the closing
    /// line (the lever arm gravity has about it once the fingers hold: a cause of slips) and
    /// its signed offset along the closing axis from the grasp centre. Logged, never shown to
    /// the planner.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub com_offset_m: Option<[f64; 2]>,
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

/// Longest accepted line of `trials.jsonl`, bytes (a record is under 1 kB).
pub const MAX_LINE_BYTES: usize = 1 << 20;

/// What [`load_checked`] skipped.
#[derive(Clone, Debug, Default, PartialEq, Eq, Serialize)]
pub struct LoadReport {
    /// Records read.
    pub records: usize,
    /// The last line had no newline and did not parse: a write cut by a kill (expected, dropped).
    pub torn_last_line: bool,
    /// Empty lines skipped.
    pub empty_lines: usize,
    /// Heaps dropped because some of their records are missing (a run killed mid-heap).
    pub partial_heaps: usize,
    /// Records dropped as exact repeats of an action already read.
    pub repeated_records: usize,
}

/// Reads `trials.jsonl`, keeping only complete heaps (all `heap_actions` lines present, once).
/// A torn last line (no newline, not JSON) and partial heaps are dropped and counted; any other
/// line that is not a record — garbage in the middle of the file, a line longer than
/// [`MAX_LINE_BYTES`] — is an error naming the file and line. Records may carry fields this
/// version does not know (they are ignored). A missing file is an empty run.
pub fn load_checked(path: &Path) -> Result<(BTreeMap<HeapKey, Vec<TrialRecord>>, LoadReport)> {
    if !path.exists() {
        return Ok((BTreeMap::new(), LoadReport::default()));
    }
    let f = std::fs::File::open(path)
        .map_err(|e| EvalError::Records(format!("{}: {e}", path.display())))?;
    parse_trials(std::io::BufReader::new(f), path)
}

/// [`load_checked`] on any reader (`path` names it in errors).
pub fn parse_trials(
    mut reader: impl BufRead,
    path: &Path,
) -> Result<(BTreeMap<HeapKey, Vec<TrialRecord>>, LoadReport)> {
    let mut by_heap: BTreeMap<HeapKey, Vec<TrialRecord>> = BTreeMap::new();
    let mut report = LoadReport::default();
    let at = |n: usize| format!("{}:{n}", path.display());
    let mut line = Vec::new();
    let mut n = 0usize;
    loop {
        line.clear();
        let got = (&mut reader)
            .take(MAX_LINE_BYTES as u64 + 1)
            .read_until(b'\n', &mut line)
            .map_err(|e| EvalError::Records(format!("{}: {e}", path.display())))?;
        if got == 0 {
            break;
        }
        n += 1;
        let complete = line.last() == Some(&b'\n');
        if !complete && line.len() > MAX_LINE_BYTES {
            return Err(EvalError::Records(format!(
                "{}: line longer than {MAX_LINE_BYTES} bytes",
                at(n)
            )));
        }
        let text = String::from_utf8_lossy(&line);
        let text = text.trim();
        if text.is_empty() {
            report.empty_lines += 1;
            continue;
        }
        match serde_json::from_str::<TrialRecord>(text) {
            Ok(r) => {
                report.records += 1;
                by_heap
                    .entry((r.config.clone(), r.heap))
                    .or_default()
                    .push(r);
            }
            Err(_) if !complete => {
                // Only the last line can lack its newline.
                report.torn_last_line = true;
            }
            Err(e) => {
                return Err(EvalError::Records(format!(
                    "{}: not a trial record: {e}",
                    at(n)
                )));
            }
        }
    }
    by_heap.retain(|_, rs| {
        rs.sort_by_key(|r| r.action_index);
        let before = rs.len();
        rs.dedup_by(|a, b| a == b);
        report.repeated_records += before - rs.len();
        let ok = rs.len() == rs[0].heap_actions
            && rs.iter().enumerate().all(|(i, r)| r.action_index == i);
        if !ok {
            report.partial_heaps += 1;
        }
        ok
    });
    Ok((by_heap, report))
}

/// [`load_checked`] without the report, with its errors as I/O errors (for resuming a run).
pub fn load_complete(path: &Path) -> std::io::Result<BTreeMap<HeapKey, Vec<TrialRecord>>> {
    load_checked(path)
        .map(|(h, _)| h)
        .map_err(|m| std::io::Error::new(std::io::ErrorKind::InvalidData, m))
}

/// Rewrites `path` with exactly these heaps (in key order), atomically (see
/// [`crate::io::write_atomic`]: a symbolic link is followed, not replaced).
pub fn rewrite(path: &Path, heaps: &BTreeMap<HeapKey, Vec<TrialRecord>>) -> std::io::Result<()> {
    let mut buf = Vec::new();
    for rs in heaps.values() {
        for r in rs {
            serde_json::to_writer(&mut buf, r).map_err(std::io::Error::other)?;
            buf.push(b'\n');
        }
    }
    crate::io::write_atomic(path, &buf).map_err(|e| std::io::Error::other(e.to_string()))
}
