//! Why grasps fail and what pushes do: cause tables, success per object kind, push effect and
//! how well the planner's and the clutter model's scores predict a failure (ROC AUC).

use crate::records::TrialRecord;
use serde::Serialize;
use std::collections::BTreeMap;
use std::fmt::Write as _;

/// Grasp causes in table order (the simulator's `GraspCause` names).
pub const CAUSES: [&str; 8] = [
    "success",
    "multi_pick",
    "descent_collision",
    "missed",
    "empty_close",
    "slipped_lift",
    "slipped_hold",
    "invalid",
];

/// Attempts and clean single picks of one object kind.
#[derive(Clone, Debug, Default, Serialize)]
pub struct KindRate {
    /// Grasp attempts whose centre lay on this kind.
    pub attempts: usize,
    /// Of them, single-object successes.
    pub successes: usize,
}

/// What the pushes of a configuration did.
#[derive(Clone, Debug, Default, Serialize)]
pub struct PushStats {
    /// Pushes executed.
    pub pushes: usize,
    /// Pushes that moved at least one object by more than 5 mm.
    pub moved_any: usize,
    /// Pushes whose target (the object under the push origin) had a measured clearance before
    /// and after.
    pub measured: usize,
    /// Of those, pushes that increased the target's clearance by more than 5 mm.
    pub clearance_increased: usize,
    /// Mean clearance change of the measured pushes, metres.
    pub mean_clearance_gain_m: Option<f64>,
    /// Objects lost during pushes.
    pub lost: usize,
}

/// ROC AUC of risk scores for a failed attempt (not a clean single pick): the probability that a
/// failed attempt scores higher than a successful one (0.5 = no information).
#[derive(Clone, Debug, Default, Serialize)]
pub struct FailurePrediction {
    /// Attempts with a score.
    pub attempts: usize,
    /// Local clutter score of the executed grasp.
    pub local_clutter: Option<f64>,
    /// 100 − GDI.
    pub gdi: Option<f64>,
    /// 100 − GDI+.
    pub gdi_plus: Option<f64>,
}

/// The cause analysis of one configuration.
#[derive(Clone, Debug, Default, Serialize)]
pub struct CauseSummary {
    /// Grasp attempts per cause.
    pub causes: BTreeMap<String, usize>,
    /// What stopped the descents that ended as `descent_collision` (`target`, `neighbour`,
    /// `both`).
    pub collision_contacts: BTreeMap<String, usize>,
    /// Grasp attempts per cause in each objects-in-scene bin.
    pub causes_by_objects: Vec<(String, BTreeMap<String, usize>)>,
    /// Per object kind under the grasp centre (`table` when none).
    pub by_kind: BTreeMap<String, KindRate>,
    /// Push effect.
    pub pushes: PushStats,
    /// Failure prediction.
    pub prediction: FailurePrediction,
    /// Mean commanded opening of the grasps, metres.
    pub mean_opening_m: Option<f64>,
}

fn clean_success(r: &TrialRecord) -> bool {
    r.success && !r.multi_pick
}

/// Mann–Whitney AUC of `score` for `positive` (ties count half). `None` without both classes.
pub fn auc(pairs: &[(f64, bool)]) -> Option<f64> {
    let mut v: Vec<(f64, bool)> = pairs
        .iter()
        .copied()
        .filter(|(s, _)| s.is_finite())
        .collect();
    let n_pos = v.iter().filter(|p| p.1).count();
    let n_neg = v.len() - n_pos;
    if n_pos == 0 || n_neg == 0 {
        return None;
    }
    v.sort_by(|a, b| a.0.total_cmp(&b.0));
    // Average ranks over ties.
    let mut rank_sum_pos = 0.0;
    let mut i = 0;
    while i < v.len() {
        let mut j = i;
        while j + 1 < v.len() && v[j + 1].0 == v[i].0 {
            j += 1;
        }
        let avg = (i + j) as f64 / 2.0 + 1.0;
        rank_sum_pos += avg * v[i..=j].iter().filter(|p| p.1).count() as f64;
        i = j + 1;
    }
    let np = n_pos as f64;
    Some((rank_sum_pos - np * (np + 1.0) / 2.0) / (np * n_neg as f64))
}

/// The cause analysis of `records` (the attempts counted by the metrics); `bin_of` maps the
/// objects on the table to a bin index of `bins`.
pub fn analyse(
    records: &[TrialRecord],
    bins: &[&str],
    bin_of: impl Fn(usize) -> usize,
) -> CauseSummary {
    let mut s = CauseSummary {
        causes_by_objects: bins
            .iter()
            .map(|b| (b.to_string(), BTreeMap::new()))
            .collect(),
        ..Default::default()
    };
    let (mut lc, mut gdi, mut gdip) = (Vec::new(), Vec::new(), Vec::new());
    let (mut open_sum, mut open_n) = (0.0, 0usize);
    let (mut gain_sum, mut gain_n) = (0.0, 0usize);
    for r in records {
        if r.is_grasp() {
            let cause = r.cause.clone().unwrap_or_else(|| "unknown".into());
            *s.causes.entry(cause.clone()).or_default() += 1;
            if let Some(c) = &r.contact {
                *s.collision_contacts.entry(c.clone()).or_default() += 1;
            }
            if let Some((_, m)) = s.causes_by_objects.get_mut(bin_of(r.objects_before)) {
                *m.entry(cause).or_default() += 1;
            }
            let kind = s
                .by_kind
                .entry(r.target.clone().unwrap_or_else(|| "table".into()))
                .or_default();
            kind.attempts += 1;
            kind.successes += clean_success(r) as usize;
            let failed = !clean_success(r);
            if let Some(l) = r.local_clutter {
                lc.push((l, failed));
            }
            if let Some(g) = r.gdi {
                gdi.push((100.0 - g, failed));
            }
            if let Some(g) = r.gdi_plus {
                gdip.push((100.0 - g, failed));
            }
            if let Some(o) = r.opening_m {
                open_sum += o;
                open_n += 1;
            }
        } else if r.action == "push" {
            let p = &mut s.pushes;
            p.pushes += 1;
            p.moved_any += (r.moved > 0) as usize;
            p.lost += r.lost;
            if let (Some(a), Some(b)) = (r.clearance_before, r.clearance_after) {
                p.measured += 1;
                p.clearance_increased += (b > a + 0.005) as usize;
                gain_sum += b - a;
                gain_n += 1;
            }
        }
    }
    s.pushes.mean_clearance_gain_m = (gain_n > 0).then(|| gain_sum / gain_n as f64);
    s.mean_opening_m = (open_n > 0).then(|| open_sum / open_n as f64);
    s.prediction = FailurePrediction {
        attempts: gdi.len().max(lc.len()),
        local_clutter: auc(&lc),
        gdi: auc(&gdi),
        gdi_plus: auc(&gdip),
    };
    s
}

fn cell(m: &BTreeMap<String, usize>, k: &str) -> usize {
    m.get(k).copied().unwrap_or(0)
}

fn opt(x: Option<f64>, digits: usize) -> String {
    x.map_or("-".into(), |v| format!("{v:.digits$}"))
}

/// Markdown tables of the cause analyses of several configurations.
pub fn markdown(rows: &[(&str, &CauseSummary)]) -> String {
    let mut md = String::new();
    let _ = writeln!(
        md,
        "\nGrasp causes (attempts; ground truth from the simulator):\n"
    );
    let _ = writeln!(
        md,
        "| config | {} | contact target / neighbour / both |",
        CAUSES.join(" | ")
    );
    let _ = writeln!(md, "|---|{}---|", "---|".repeat(CAUSES.len()));
    for (name, c) in rows {
        let cells: Vec<String> = CAUSES
            .iter()
            .map(|k| cell(&c.causes, k).to_string())
            .collect();
        let _ = writeln!(
            md,
            "| {name} | {} | {} / {} / {} |",
            cells.join(" | "),
            cell(&c.collision_contacts, "target"),
            cell(&c.collision_contacts, "neighbour"),
            cell(&c.collision_contacts, "both")
        );
    }
    let _ = writeln!(
        md,
        "\nCauses per objects-in-scene bin (success / multi / collision / missed / empty / slipped lift / slipped hold):\n"
    );
    if let Some((_, first)) = rows.first() {
        let heads: Vec<&str> = first
            .causes_by_objects
            .iter()
            .map(|(b, _)| b.as_str())
            .collect();
        let _ = writeln!(md, "| config | {} |", heads.join(" | "));
        let _ = writeln!(md, "|---|{}", "---|".repeat(heads.len()));
    }
    for (name, c) in rows {
        let cells: Vec<String> = c
            .causes_by_objects
            .iter()
            .map(|(_, m)| {
                CAUSES[..7]
                    .iter()
                    .map(|k| cell(m, k).to_string())
                    .collect::<Vec<_>>()
                    .join("/")
            })
            .collect();
        let _ = writeln!(md, "| {name} | {} |", cells.join(" | "));
    }
    let _ = writeln!(
        md,
        "\nFailure prediction (ROC AUC for a failed attempt; 0.5 = no information) and pushes:\n"
    );
    let _ = writeln!(
        md,
        "| config | AUC local clutter | AUC 100−GDI | AUC 100−GDI+ | mean opening m | pushes | moved any | clearance up / measured | mean clearance gain m | lost in pushes |"
    );
    let _ = writeln!(md, "|---|---|---|---|---|---|---|---|---|---|");
    for (name, c) in rows {
        let p = &c.pushes;
        let _ = writeln!(
            md,
            "| {name} | {} | {} | {} | {} | {} | {} | {} / {} | {} | {} |",
            opt(c.prediction.local_clutter, 3),
            opt(c.prediction.gdi, 3),
            opt(c.prediction.gdi_plus, 3),
            opt(c.mean_opening_m, 3),
            p.pushes,
            p.moved_any,
            p.clearance_increased,
            p.measured,
            opt(p.mean_clearance_gain_m, 3),
            p.lost
        );
    }
    let _ = writeln!(
        md,
        "\nClean single-pick success per object kind under the grasp centre (successes / attempts):\n"
    );
    let mut kinds: BTreeMap<&str, Vec<String>> = BTreeMap::new();
    for (i, (_, c)) in rows.iter().enumerate() {
        for (k, r) in &c.by_kind {
            let e = kinds
                .entry(k.as_str())
                .or_insert_with(|| vec!["-".into(); rows.len()]);
            e[i] = format!("{}/{}", r.successes, r.attempts);
        }
    }
    let names: Vec<&str> = rows.iter().map(|(n, _)| *n).collect();
    let _ = writeln!(md, "| kind | {} |", names.join(" | "));
    let _ = writeln!(md, "|---|{}", "---|".repeat(names.len()));
    for (k, cells) in kinds {
        let _ = writeln!(md, "| {k} | {} |", cells.join(" | "));
    }
    md
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn auc_of_known_orderings() {
        // Perfect separation, perfect inversion, no information, ties count half.
        let perfect = [(1.0, false), (2.0, false), (3.0, true), (4.0, true)];
        assert_eq!(auc(&perfect), Some(1.0));
        let inverted: Vec<(f64, bool)> = perfect.iter().map(|&(s, p)| (-s, p)).collect();
        assert_eq!(auc(&inverted), Some(0.0));
        assert_eq!(auc(&[(1.0, true), (1.0, false)]), Some(0.5));
        // One of the four positive/negative pairs is mis-ordered.
        let one_wrong = [(1.0, false), (3.0, false), (2.0, true), (4.0, true)];
        assert_eq!(auc(&one_wrong), Some(0.75));
        assert_eq!(auc(&[(1.0, true)]), None);
    }

    #[test]
    fn analysis_counts_causes_kinds_and_pushes() {
        let g = |cause: &str, success: bool, multi: bool, n: usize, kind: &str| TrialRecord {
            action: "grasp".into(),
            cause: Some(cause.into()),
            success,
            multi_pick: multi,
            objects_before: n,
            target: Some(kind.into()),
            gdi: Some(if success { 90.0 } else { 40.0 }),
            local_clutter: Some(if success { 1.0 } else { 2.0 }),
            ..Default::default()
        };
        let push = TrialRecord {
            action: "push".into(),
            moved: 2,
            clearance_before: Some(0.0),
            clearance_after: Some(0.03),
            ..Default::default()
        };
        let recs = vec![
            g("success", true, false, 3, "apple"),
            g("multi_pick", true, true, 12, "apple"),
            g("descent_collision", false, false, 12, "mug"),
            push,
        ];
        let s = analyse(&recs, &["1-5", "6-10", "11-15", "16-20"], |n| {
            (n.saturating_sub(1) / 5).min(3)
        });
        assert_eq!(s.causes["success"], 1);
        assert_eq!(s.causes["descent_collision"], 1);
        assert_eq!(s.causes_by_objects[2].1["multi_pick"], 1);
        assert_eq!(s.by_kind["apple"].attempts, 2);
        assert_eq!(s.by_kind["apple"].successes, 1);
        assert_eq!(s.pushes.clearance_increased, 1);
        assert_eq!(s.prediction.gdi, Some(1.0 - 0.25));
        assert!(markdown(&[("x", &s)]).contains("descent_collision"));
    }
}
