//! The paper's metrics with 95 % Wilson intervals.

use crate::records::TrialRecord;
use serde::Serialize;

/// A rate with its 95 % Wilson score interval.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct Rate {
    /// Successes.
    pub k: usize,
    /// Trials.
    pub n: usize,
    /// k / n (0 when n = 0).
    pub value: f64,
    /// Lower bound of the 95 % Wilson interval.
    pub lo: f64,
    /// Upper bound of the 95 % Wilson interval.
    pub hi: f64,
}

/// The 95 % Wilson score interval of k successes in n trials.
pub fn wilson(k: usize, n: usize) -> Rate {
    if n == 0 {
        return Rate {
            k,
            n,
            value: 0.0,
            lo: 0.0,
            hi: 1.0,
        };
    }
    let z = 1.959_963_984_540_054f64;
    let (kf, nf) = (k as f64, n as f64);
    let p = kf / nf;
    let den = 1.0 + z * z / nf;
    let centre = (p + z * z / (2.0 * nf)) / den;
    let half = z * ((p * (1.0 - p) / nf) + z * z / (4.0 * nf * nf)).sqrt() / den;
    Rate {
        k,
        n,
        value: p,
        lo: (centre - half).max(0.0),
        hi: (centre + half).min(1.0),
    }
}

/// Metrics of a set of actions (paper §IV-B).
#[derive(Clone, Debug, Serialize)]
pub struct Metrics {
    /// Grasp attempts.
    pub attempts: usize,
    /// Pushes executed.
    pub pushes: usize,
    /// Grasp success: successful grasps / attempts.
    pub gs: Rate,
    /// Multi-object picks / attempts.
    pub mpc: Rate,
    /// Grasp success counting multi-picks as failures.
    pub gs_wm: Rate,
    /// Successful picks per hour of robot plus planning time.
    pub mpph: f64,
    /// Mean planning time per action, ms.
    pub mean_planning_ms: f64,
    /// Mean robot time per action, s.
    pub mean_robot_s: f64,
    /// Objects lost.
    pub lost: usize,
    /// Heaps ended by a simulator error (their completed actions still count).
    pub sim_errors: usize,
    /// Mean local clutter of the executed grasps.
    pub mean_local_clutter: Option<f64>,
}

/// Metrics over `records` (every action counts for time; grasps for the rates).
pub fn metrics<'a>(records: impl IntoIterator<Item = &'a TrialRecord>) -> Metrics {
    let (mut att, mut succ, mut multi, mut pushes, mut lost) = (0, 0, 0, 0, 0);
    let (mut plan_ms, mut robot_s, mut actions) = (0.0, 0.0, 0usize);
    let (mut lc_sum, mut lc_n) = (0.0, 0usize);
    let mut sim_errors = 0usize;
    for r in records {
        sim_errors += (r.action == "error") as usize;
        if r.action == "done" || r.action == "error" {
            continue;
        }
        actions += 1;
        plan_ms += r.planning_ms;
        robot_s += r.robot_s;
        lost += r.lost;
        if r.is_grasp() {
            att += 1;
            succ += r.success as usize;
            multi += r.multi_pick as usize;
            if let Some(l) = r.local_clutter {
                lc_sum += l;
                lc_n += 1;
            }
        } else if r.action == "push" {
            pushes += 1;
        }
    }
    let hours = (robot_s + plan_ms / 1e3) / 3600.0;
    Metrics {
        attempts: att,
        pushes,
        gs: wilson(succ, att),
        mpc: wilson(multi, att),
        gs_wm: wilson(succ - multi, att),
        mpph: if hours > 0.0 {
            succ as f64 / hours
        } else {
            0.0
        },
        mean_planning_ms: if actions > 0 {
            plan_ms / actions as f64
        } else {
            0.0
        },
        mean_robot_s: if actions > 0 {
            robot_s / actions as f64
        } else {
            0.0
        },
        lost,
        sim_errors,
        mean_local_clutter: (lc_n > 0).then(|| lc_sum / lc_n as f64),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn wilson_matches_known_values() {
        // 8 of 10: the textbook 95 % Wilson interval is [0.490, 0.943].
        let r = wilson(8, 10);
        assert!(
            (r.lo - 0.4902).abs() < 1e-3 && (r.hi - 0.9433).abs() < 1e-3,
            "{r:?}"
        );
        let r = wilson(0, 20);
        assert_eq!(r.lo, 0.0);
        assert!((r.hi - 0.1611).abs() < 1e-3);
    }
}
