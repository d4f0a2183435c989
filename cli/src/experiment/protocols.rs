//! The paper's experiments and the VGN benchmark: configurations, summaries, tables and plots.

use super::causes::{CauseSummary, analyse};
use super::episode::{HeapSetup, Protocol, removed};
use super::plots;
use super::records::{HeapKey, TrialRecord};
use super::runner::{Config, first_attempts};
use super::stats::{Metrics, metrics};
use dispick::grasp::{GdiParams, GdiPlanner, KPolicy, Lct};
use dispick::kestimate::{KEstimator, KModel};
use dispick::{Picker, PolicyParams, Variant};
use serde::Serialize;
use std::collections::BTreeMap;
use std::fmt::Write as _;
use std::path::Path;

/// The experiments `dispick experiment` knows.
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum Experiment {
    /// Table I: GS, MPC, GS_wm, MPPH of the four variants.
    Table,
    /// Fig. 6: GS vs number of objects for Naive k = 5/10/15/20, Exact and Estimate.
    KAblation,
    /// Fig. 7: GS over LCT x HCT for the grasp-only optimised planner.
    GdiSweep,
    /// Fig. 8: local clutter, MPC and GS per objects-in-scene bin, grasp-only vs Disperse+Grasp.
    ClutterEffect,
    /// The VGN/GIGA clutter-removal protocol: GSR and DR over seeds.
    Vgn,
    /// Calibration of Disperse+Grasp's clutter thresholds: GS over T_global x T_local.
    ThresholdSweep,
    /// The isolated-object ceiling: one object per heap, each kind of the default mix in turn,
    /// first grasp only.
    Singles,
}

impl Experiment {
    /// The name used in folders and records.
    pub fn name(&self) -> &'static str {
        match self {
            Experiment::Table => "table",
            Experiment::KAblation => "k-ablation",
            Experiment::GdiSweep => "gdi-sweep",
            Experiment::ClutterEffect => "clutter-effect",
            Experiment::Vgn => "vgn",
            Experiment::ThresholdSweep => "threshold-sweep",
            Experiment::Singles => "singles",
        }
    }

    /// Default number of trials per configuration (grasp attempts; rounds per seed for VGN).
    pub fn default_trials(&self) -> usize {
        match self {
            Experiment::Table => 2000,
            Experiment::KAblation | Experiment::ClutterEffect => 500,
            Experiment::GdiSweep | Experiment::ThresholdSweep => 100,
            Experiment::Vgn => 100,
            Experiment::Singles => 260,
        }
    }
}

/// LCT values of the sweep, metres.
pub const SWEEP_LCT_M: [f64; 6] = [0.015, 0.025, 0.035, 0.045, 0.055, 0.065];
/// HCT values of the sweep, metres.
pub const SWEEP_HCT_M: [f64; 5] = [0.005, 0.01, 0.02, 0.03, 0.04];
/// T_global values of the threshold sweep.
pub const SWEEP_T_GLOBAL: [f64; 3] = [2.0, 2.5, 3.0];
/// T_local values of the threshold sweep.
pub const SWEEP_T_LOCAL: [f64; 3] = [3.5, 4.5, 5.5];
/// Seeds of the VGN protocol.
pub const VGN_SEEDS: u64 = 5;

fn variant_config(
    v: Variant,
    trials: usize,
    base_seed: u64,
    setup: &HeapSetup,
    config: Option<&Path>,
) -> Config {
    let config = config.map(Path::to_path_buf);
    Config {
        label: v.name().into(),
        make: Box::new(move |seed| {
            crate::plan::build_picker(v, seed, config.as_deref()).map_err(|e| e.to_string())
        }),
        setup: setup.clone(),
        trials,
        per_heap: false,
        base_seed,
    }
}

fn optim_with(
    estimator: KEstimator,
    label: String,
    trials: usize,
    seed: u64,
    setup: &HeapSetup,
) -> Config {
    Config {
        label,
        make: Box::new(move |s| {
            Picker::builder()
                .grasp_planner(
                    GdiPlanner::new(dispick::grasp_optim_params()).map_err(|e| e.to_string())?,
                )
                .estimator(estimator)
                .policy(PolicyParams::grasp_only())
                .seed(s)
                .build()
                .map_err(|e| e.to_string())
        }),
        setup: setup.clone(),
        trials,
        per_heap: false,
        base_seed: seed,
    }
}

/// The configurations of an experiment. `config` (a `params.toml` as `dispick plan --config`
/// reads it) overlays every variant-based configuration (table, clutter-effect, vgn).
pub fn configs(
    e: Experiment,
    trials: usize,
    base_seed: u64,
    setup: &HeapSetup,
    config: Option<&Path>,
) -> Vec<Config> {
    match e {
        Experiment::Table => Variant::ALL
            .iter()
            .map(|&v| variant_config(v, trials, base_seed, setup, config))
            .collect(),
        Experiment::KAblation => {
            let mut c: Vec<Config> = [5usize, 10, 15, 20]
                .iter()
                .map(|&k| {
                    optim_with(
                        KEstimator::naive(k),
                        format!("naive-{k}"),
                        trials,
                        base_seed,
                        setup,
                    )
                })
                .collect();
            c.push(optim_with(
                KEstimator::exact(),
                "exact".into(),
                trials,
                base_seed,
                setup,
            ));
            c.push(optim_with(
                KEstimator::regression(KModel::default()),
                "estimate".into(),
                trials,
                base_seed,
                setup,
            ));
            c
        }
        Experiment::GdiSweep => {
            let mut c = Vec::new();
            for &lct in &SWEEP_LCT_M {
                for &hct in &SWEEP_HCT_M {
                    let params = GdiParams {
                        lct: Lct::Metres(lct),
                        hct_m: hct,
                        k_policy: KPolicy::Fixed(10),
                        ..GdiParams::default()
                    };
                    c.push(Config {
                        label: format!("lct{lct}-hct{hct}"),
                        make: Box::new(move |s| {
                            Picker::builder()
                                .grasp_planner(GdiPlanner::new(params).map_err(|e| e.to_string())?)
                                .estimator(KEstimator::naive(10))
                                .policy(PolicyParams::grasp_only())
                                .seed(s)
                                .build()
                                .map_err(|e| e.to_string())
                        }),
                        setup: setup.clone(),
                        trials,
                        per_heap: false,
                        base_seed,
                    });
                }
            }
            c
        }
        Experiment::ThresholdSweep => {
            let mut c = Vec::new();
            for &tg in &SWEEP_T_GLOBAL {
                for &tl in &SWEEP_T_LOCAL {
                    c.push(Config {
                        label: format!("tg{tg}-tl{tl}"),
                        make: Box::new(move |s| {
                            Picker::builder()
                                .grasp_planner(
                                    GdiPlanner::new(dispick::grasp_optim_params())
                                        .map_err(|e| e.to_string())?,
                                )
                                .policy(PolicyParams {
                                    t_global: tg,
                                    t_local: tl,
                                    ..PolicyParams::default()
                                })
                                .seed(s)
                                .build()
                                .map_err(|e| e.to_string())
                        }),
                        setup: setup.clone(),
                        trials,
                        per_heap: false,
                        base_seed,
                    });
                }
            }
            c
        }
        Experiment::Singles => {
            let setup = HeapSetup {
                protocol: Protocol::Singles,
                ..setup.clone()
            };
            Variant::ALL
                .iter()
                .map(|&v| {
                    let mut c = variant_config(v, trials, base_seed, &setup, config);
                    c.per_heap = true;
                    c
                })
                .collect()
        }
        Experiment::ClutterEffect => [
            Variant::GraspOptimAdaptive,
            Variant::DisperseGrasp,
            Variant::DisperseGraspPlus,
        ]
        .iter()
        .map(|&v| variant_config(v, trials, base_seed, setup, config))
        .collect(),
        Experiment::Vgn => {
            let setup = HeapSetup {
                protocol: Protocol::Vgn,
                ..setup.clone()
            };
            let mut c = Vec::new();
            for v in [
                Variant::GraspOptimAdaptive,
                Variant::DisperseGrasp,
                Variant::DisperseGraspPlus,
            ] {
                for s in 0..VGN_SEEDS {
                    let mut cfg =
                        variant_config(v, trials, base_seed.wrapping_add(s), &setup, config);
                    cfg.label = format!("{}/seed{s}", v.name());
                    cfg.per_heap = true;
                    c.push(cfg);
                }
            }
            c
        }
    }
}

/// One configuration's result.
#[derive(Clone, Debug, Serialize)]
pub struct ConfigSummary {
    /// Label.
    pub config: String,
    /// Heaps used.
    pub heaps: usize,
    /// Metrics over the first `trials` attempts.
    pub metrics: Metrics,
    /// Objects removed / objects dropped (VGN's declutter rate), over the heaps used.
    pub declutter_rate: f64,
    /// Per objects-in-scene bin (1-5, 6-10, 11-15, 16-20): metrics.
    pub by_objects: Vec<(String, Metrics)>,
    /// Failure causes, success per object kind, push effect, failure prediction.
    pub causes: CauseSummary,
}

/// Everything an experiment writes into `summary.json`.
#[derive(Clone, Debug, Serialize)]
pub struct Summary {
    /// Experiment name.
    pub experiment: String,
    /// Trials per configuration.
    pub trials: usize,
    /// Configurations.
    pub configs: Vec<ConfigSummary>,
    /// The command that produced the records.
    pub command: String,
}

fn bin_of(n: usize) -> usize {
    (n.saturating_sub(1) / 5).min(3)
}

const BINS: [&str; 4] = ["1-5", "6-10", "11-15", "16-20"];

/// Summarises the first `trials` attempts (heaps for VGN) of every configuration.
pub fn summarise(
    e: Experiment,
    configs: &[Config],
    heaps: &BTreeMap<HeapKey, Vec<TrialRecord>>,
    command: &str,
) -> Result<Summary, String> {
    let mut out = Vec::new();
    for c in configs {
        let recs = first_attempts(heaps, &c.label, c.trials, c.per_heap)?;
        let mut by_heap: BTreeMap<u64, Vec<&TrialRecord>> = BTreeMap::new();
        for r in &recs {
            by_heap.entry(r.heap).or_default().push(r);
        }
        let (mut rem, mut dropped) = (0usize, 0usize);
        for rs in by_heap.values() {
            let owned: Vec<TrialRecord> = rs.iter().map(|r| (*r).clone()).collect();
            rem += removed(&owned);
            dropped += rs[0].heap_objects;
        }
        let by_objects = (0..4)
            .map(|b| {
                (
                    BINS[b].to_string(),
                    metrics(recs.iter().filter(|r| bin_of(r.objects_before) == b)),
                )
            })
            .collect();
        out.push(ConfigSummary {
            config: c.label.clone(),
            heaps: by_heap.len(),
            metrics: metrics(&recs),
            declutter_rate: if dropped > 0 {
                rem as f64 / dropped as f64
            } else {
                0.0
            },
            by_objects,
            causes: analyse(&recs, &BINS, bin_of),
        });
    }
    Ok(Summary {
        experiment: e.name().into(),
        trials: configs.first().map_or(0, |c| c.trials),
        configs: out,
        command: command.into(),
    })
}

fn pct(r: &super::stats::Rate) -> String {
    format!(
        "{:.1} [{:.1}, {:.1}]",
        100.0 * r.value,
        100.0 * r.lo,
        100.0 * r.hi
    )
}

/// Writes `summary.json`, `results.md` and the plots of an experiment into `out`.
pub fn write_outputs(e: Experiment, s: &Summary, out: &Path) -> Result<(), String> {
    let json = serde_json::to_string_pretty(s).map_err(|e| e.to_string())?;
    write_atomic(&out.join("summary.json"), json.as_bytes())?;
    let mut md = String::new();
    let _ = writeln!(
        md,
        "# {} ({} trials per configuration)\n",
        s.experiment, s.trials
    );
    let _ = writeln!(md, "Command: `{}`\n", s.command);
    match e {
        Experiment::Vgn => {
            let _ = writeln!(
                md,
                "| policy | GSR % (mean ± std over seeds) | DR % (mean ± std) | rounds |"
            );
            let _ = writeln!(md, "|---|---|---|---|");
            for (name, gsr, dr, rounds) in vgn_rows(s) {
                let _ = writeln!(
                    md,
                    "| {name} | {:.1} ± {:.1} | {:.1} ± {:.1} | {rounds} |",
                    gsr.0, gsr.1, dr.0, dr.1
                );
            }
        }
        _ => {
            let _ = writeln!(
                md,
                "| config | attempts | pushes | GS % [95 % CI] | MPC % | GS_wm % | MPPH | plan ms | lost |"
            );
            let _ = writeln!(md, "|---|---|---|---|---|---|---|---|---|");
            for c in &s.configs {
                let m = &c.metrics;
                let _ = writeln!(
                    md,
                    "| {} | {} | {} | {} | {} | {} | {:.0} | {:.1} | {} |",
                    c.config,
                    m.attempts,
                    m.pushes,
                    pct(&m.gs),
                    pct(&m.mpc),
                    pct(&m.gs_wm),
                    m.mpph,
                    m.mean_planning_ms,
                    m.lost
                );
            }
            let _ = writeln!(
                md,
                "\nPer objects-in-scene bin (GS % / MPC % / mean local clutter / attempts):\n"
            );
            let _ = writeln!(md, "| config | {} |", BINS.join(" | "));
            let _ = writeln!(md, "|---|---|---|---|---|");
            for c in &s.configs {
                let cells: Vec<String> = c
                    .by_objects
                    .iter()
                    .map(|(_, m)| {
                        format!(
                            "{:.0} / {:.0} / {} / {}",
                            100.0 * m.gs.value,
                            100.0 * m.mpc.value,
                            m.mean_local_clutter
                                .map_or("-".into(), |l| format!("{l:.2}")),
                            m.attempts
                        )
                    })
                    .collect();
                let _ = writeln!(md, "| {} | {} |", c.config, cells.join(" | "));
            }
        }
    }
    let rows: Vec<(&str, &CauseSummary)> = s
        .configs
        .iter()
        .map(|c| (c.config.as_str(), &c.causes))
        .collect();
    md.push_str(&super::causes::markdown(&rows));
    write_atomic(&out.join("results.md"), md.as_bytes())?;
    plot(e, s, out)
}

/// (policy, GSR mean ± std, DR mean ± std, rounds).
type VgnRow = (String, (f64, f64), (f64, f64), usize);

fn vgn_rows(s: &Summary) -> Vec<VgnRow> {
    let mut groups: BTreeMap<String, Vec<&ConfigSummary>> = BTreeMap::new();
    for c in &s.configs {
        let name = c.config.split('/').next().unwrap_or(&c.config).to_string();
        groups.entry(name).or_default().push(c);
    }
    groups
        .into_iter()
        .map(|(name, cs)| {
            let gsr: Vec<f64> = cs.iter().map(|c| 100.0 * c.metrics.gs.value).collect();
            let dr: Vec<f64> = cs.iter().map(|c| 100.0 * c.declutter_rate).collect();
            let rounds = cs.iter().map(|c| c.heaps).sum();
            (name, mean_std(&gsr), mean_std(&dr), rounds)
        })
        .collect()
}

fn mean_std(x: &[f64]) -> (f64, f64) {
    let n = x.len().max(1) as f64;
    let m = x.iter().sum::<f64>() / n;
    let v = x.iter().map(|a| (a - m).powi(2)).sum::<f64>() / (n - 1.0).max(1.0);
    (m, v.sqrt())
}

fn plot(e: Experiment, s: &Summary, out: &Path) -> Result<(), String> {
    let labels: Vec<String> = s.configs.iter().map(|c| c.config.clone()).collect();
    let tri = |f: fn(&Metrics) -> &super::stats::Rate| -> Vec<(f64, f64, f64)> {
        s.configs
            .iter()
            .map(|c| {
                let r = f(&c.metrics);
                (100.0 * r.value, 100.0 * r.lo, 100.0 * r.hi)
            })
            .collect()
    };
    match e {
        Experiment::Table => {
            // The paper's simulation results (Table I): GS, MPC, GS_wm per variant.
            let paper = |label: &str| -> Option<[f64; 3]> {
                match label {
                    "baseline" => Some([75.2, 3.7, 71.5]),
                    "grasp-optim" => Some([77.5, 3.5, 74.0]),
                    "grasp-optim-adaptive" => Some([80.9, 1.9, 79.0]),
                    "disperse-grasp" => Some([84.2, 0.4, 83.8]),
                    _ => None,
                }
            };
            let reference: Vec<Vec<Option<f64>>> = (0..3)
                .map(|k| labels.iter().map(|l| paper(l).map(|p| p[k])).collect())
                .collect();
            plots::bars_with_reference(
                &out.join("table1.png"),
                "Table I: GS, MPC and GS_wm (95 % CI); outlines: the paper's simulation",
                &labels,
                &[
                    ("GS %", tri(|m| &m.gs)),
                    ("MPC %", tri(|m| &m.mpc)),
                    ("GS_wm %", tri(|m| &m.gs_wm)),
                ],
                &reference,
                "percent",
            )
        }
        Experiment::Singles => plots::bars(
            &out.join("singles.png"),
            "Isolated objects: first-grasp success (95 % CI)",
            &labels,
            &[("GS %", tri(|m| &m.gs)), ("GS_wm %", tri(|m| &m.gs_wm))],
            "percent",
        ),
        Experiment::KAblation => {
            let series = bin_series(s, |m| 100.0 * m.gs.value);
            plots::lines(
                &out.join("fig6_k_ablation.png"),
                "Fig. 6: grasp success vs objects in scene (bin centres)",
                "objects in scene",
                "GS %",
                &series,
            )
        }
        Experiment::GdiSweep => {
            let values = grid(
                s,
                &SWEEP_LCT_M,
                &SWEEP_HCT_M,
                |x, y| format!("lct{x}-hct{y}"),
                |m| m.gs.value,
            );
            plots::heatmap(
                &out.join("fig7_gdi_sweep.png"),
                "Fig. 7: GS % over LCT x HCT",
                &SWEEP_LCT_M,
                &SWEEP_HCT_M,
                &values,
                "LCT (m)",
                "HCT (m)",
            )
        }
        Experiment::ThresholdSweep => {
            let values = grid(
                s,
                &SWEEP_T_GLOBAL,
                &SWEEP_T_LOCAL,
                |x, y| format!("tg{x}-tl{y}"),
                |m| m.gs_wm.value,
            );
            plots::heatmap(
                &out.join("threshold_sweep.png"),
                "Disperse+Grasp: GS_wm % over T_global x T_local",
                &SWEEP_T_GLOBAL,
                &SWEEP_T_LOCAL,
                &values,
                "T_global",
                "T_local",
            )
        }
        Experiment::ClutterEffect => {
            for (file, title, ylab, f) in [
                (
                    "fig8_local_clutter.png",
                    "Fig. 8a: mean local clutter of executed grasps",
                    "local clutter",
                    0,
                ),
                ("fig8_mpc.png", "Fig. 8b: multi-object picks", "MPC %", 1),
                ("fig8_gs.png", "Fig. 8c: grasp success", "GS %", 2),
            ] {
                let series = bin_series(s, |m| match f {
                    0 => m.mean_local_clutter.unwrap_or(0.0),
                    1 => 100.0 * m.mpc.value,
                    _ => 100.0 * m.gs.value,
                });
                plots::lines(&out.join(file), title, "objects in scene", ylab, &series)?;
            }
            Ok(())
        }
        Experiment::Vgn => {
            let rows = vgn_rows(s);
            let labels: Vec<String> = rows.iter().map(|r| r.0.clone()).collect();
            let gsr = rows
                .iter()
                .map(|r| (r.1.0, r.1.0 - r.1.1, r.1.0 + r.1.1))
                .collect();
            let dr = rows
                .iter()
                .map(|r| (r.2.0, r.2.0 - r.2.1, r.2.0 + r.2.1))
                .collect();
            plots::bars(
                &out.join("vgn.png"),
                "VGN protocol: GSR and DR (mean ± std over seeds)",
                &labels,
                &[("GSR %", gsr), ("DR %", dr)],
                "percent",
            )
        }
    }
}

/// `values[row][col]` of a heat map: the metric of the configuration labelled `label(xs[col],
/// ys[row])`, NaN when it did not run.
fn grid(
    s: &Summary,
    xs: &[f64],
    ys: &[f64],
    label: impl Fn(f64, f64) -> String,
    metric: impl Fn(&Metrics) -> f64,
) -> Vec<Vec<f64>> {
    ys.iter()
        .map(|&y| {
            xs.iter()
                .map(|&x| {
                    let l = label(x, y);
                    s.configs
                        .iter()
                        .find(|c| c.config == l)
                        .map_or(f64::NAN, |c| metric(&c.metrics))
                })
                .collect()
        })
        .collect()
}

/// One line per configuration: `y(metrics)` at the centre of each objects-in-scene bin that has
/// attempts.
fn bin_series(s: &Summary, y: impl Fn(&Metrics) -> f64) -> Vec<(String, Vec<(f64, f64)>)> {
    s.configs
        .iter()
        .map(|c| {
            let pts = c
                .by_objects
                .iter()
                .enumerate()
                .filter(|(_, (_, m))| m.attempts > 0)
                .map(|(b, (_, m))| (3.0 + 5.0 * b as f64, y(m)))
                .collect();
            (c.config.clone(), pts)
        })
        .collect()
}

/// Writes a file through a temporary sibling and a rename (nothing half-written).
pub fn write_atomic(path: &Path, bytes: &[u8]) -> Result<(), String> {
    let tmp = path.with_extension("tmp");
    std::fs::write(&tmp, bytes).map_err(|e| format!("{}: {e}", tmp.display()))?;
    std::fs::rename(&tmp, path).map_err(|e| format!("{}: {e}", path.display()))
}
