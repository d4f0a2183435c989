//! The paper's experiments and the VGN benchmark: configurations, summaries, tables and plots.

use crate::causes::{CauseSummary, analyse};
use crate::episode::{HeapSetup, Protocol, removed};
use crate::error::{EvalError, Result};
use crate::io::write_atomic;
#[cfg(feature = "plots")]
use crate::plots;
use crate::records::{HeapKey, TrialRecord};
use crate::runner::{Config, first_attempts};
use crate::stats::{Metrics, metrics};
use dispick::config::{Overrides, PickerConfig};
use dispick::grasp::{GdiParams, GdiPlanner, KPolicy, Lct};
use dispick::kestimate::{KEstimator, KModel};
use dispick::{Picker, PolicyParams, Variant};
use serde::Serialize;
use std::collections::BTreeMap;
use std::fmt::Write as _;
use std::path::Path;

/// The experiments `dispick experiment` knows.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[cfg_attr(feature = "clap", derive(clap::ValueEnum))]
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

/// LCT values of the sweep, metres: up to 2.5 mm short of half the 0.15 m opening, where the
/// landing zones between LCT and the rectangle's end are 2.5 mm long, two pixels at the
/// 0.7 m camera (LCT must stay below half the opening; the plates are 1 cm thick).
pub const SWEEP_LCT_M: [f64; 8] = [0.015, 0.025, 0.035, 0.045, 0.055, 0.065, 0.07, 0.0725];
/// HCT values of the sweep, metres: from none to the 0.05 m finger length.
pub const SWEEP_HCT_M: [f64; 7] = [0.0, 0.005, 0.01, 0.02, 0.03, 0.04, 0.05];
/// T_global values of the threshold sweep (centred on the 0.7 m camera's scores: its global
/// clutter reads ~5 % and its local clutter ~10 % above the 0.6 m camera's, docs/EXPERIMENTS.md).
pub const SWEEP_T_GLOBAL: [f64; 3] = [2.75, 3.25, 3.75];
/// T_local values of the threshold sweep.
pub const SWEEP_T_LOCAL: [f64; 3] = [6.0, 7.0, 8.0];
/// Seeds of the VGN protocol.
pub const VGN_SEEDS: u64 = 5;

/// A parameter file (`params.toml`, the tables `dispick plan --config` reads) applied to the
/// variants of an experiment: its name (for messages), its text (kept in the manifest) and its
/// tables.
#[derive(Clone, Debug, PartialEq)]
pub struct ParamFile {
    /// Where it came from (a path), the prefix of its error messages.
    pub name: String,
    /// The TOML text.
    pub text: String,
    /// Its override tables.
    pub overrides: Overrides,
}

impl ParamFile {
    /// Parses `text`; errors (not TOML, unknown tables) name the file.
    pub fn parse(name: impl Into<String>, text: impl Into<String>) -> Result<Self> {
        let (name, text) = (name.into(), text.into());
        let overrides = Overrides::from_toml_str(&text)
            .map_err(|m| EvalError::InvalidArgument(format!("{name}: {m}")))?;
        Ok(ParamFile {
            name,
            text,
            overrides,
        })
    }

    /// Variant `v` with this file's overrides (errors name the file, the table and the key).
    pub fn picker(&self, v: Variant, seed: u64) -> std::result::Result<Picker, String> {
        PickerConfig::with_overrides(v, &self.overrides)
            .build(seed)
            .map_err(|m| format!("{}: {m}", self.name))
    }
}

/// The picker of variant `v` (with the overrides of `config` when given).
fn variant_picker(
    v: Variant,
    seed: u64,
    config: Option<&ParamFile>,
) -> std::result::Result<Picker, String> {
    match config {
        Some(c) => c.picker(v, seed),
        None => Picker::variant(v, seed).map_err(|e| format!("--variant: {e}")),
    }
}

fn variant_config(
    v: Variant,
    trials: usize,
    base_seed: u64,
    setup: &HeapSetup,
    config: Option<&ParamFile>,
) -> Config {
    let config = config.cloned();
    Config {
        label: v.name().into(),
        make: Box::new(move |seed| variant_picker(v, seed, config.as_ref())),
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
    config: Option<&ParamFile>,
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
) -> Result<Summary> {
    summarise_configs(e.name(), configs, heaps, command)
}

/// [`summarise`] for any configurations (a user's policies): `experiment` names the run in the
/// summary.
pub fn summarise_configs<P>(
    experiment: &str,
    configs: &[Config<P>],
    heaps: &BTreeMap<HeapKey, Vec<TrialRecord>>,
    command: &str,
) -> Result<Summary> {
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
        experiment: experiment.into(),
        trials: configs.first().map_or(0, |c| c.trials),
        configs: out,
        command: command.into(),
    })
}

fn pct(r: &crate::stats::Rate) -> String {
    format!(
        "{:.1} [{:.1}, {:.1}]",
        100.0 * r.value,
        100.0 * r.lo,
        100.0 * r.hi
    )
}

/// Writes `summary.json`, `results.md` and the plots of an experiment into `out`.
pub fn write_outputs(e: Experiment, s: &Summary, out: &Path) -> Result<()> {
    let json = serde_json::to_string_pretty(s).map_err(|e| EvalError::Records(e.to_string()))?;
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
    md.push_str(&crate::causes::markdown(&rows));
    write_atomic(&out.join("results.md"), md.as_bytes())?;
    #[cfg(feature = "plots")]
    plots::experiment_plots(e, s, out)?;
    Ok(())
}

/// (policy, GSR mean ± std, DR mean ± std, rounds).
pub(crate) type VgnRow = (String, (f64, f64), (f64, f64), usize);

pub(crate) fn vgn_rows(s: &Summary) -> Vec<VgnRow> {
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
