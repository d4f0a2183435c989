//! Parameter files: the `[gdi]`, `[policy]`, `[push]`, `[singulate]` and `[kmodel]` tables that
//! override a variant's parameters (`dispick plan --config params.toml`, `experiment --config`, the Python
//! package's `Picker(config=...)`), and the documented bounds of their values.
//!
//! ```
//! use dispick::{Variant, config};
//!
//! let picker = config::picker_from_toml_str(Variant::DisperseGrasp, 7, "[policy]\ntop_n = 5")?;
//! assert_eq!(picker.params().top_n, 5);
//! let e = config::picker_from_toml_str(Variant::DisperseGrasp, 7, "[gdi]\nhct = 1").unwrap_err();
//! assert!(e.contains("gdi.hct"), "{e}");
//! # Ok::<(), String>(())
//! ```

use crate::grasp::{GdiParams, GdiPlanner, KPolicy};
use crate::kestimate::{KEstimator, KModel};
use crate::push::{FreestPointPush, PushParams};
use crate::{Picker, PolicyParams, Variant};

/// Most k-means iterations, restarts and clusters in `[gdi]` (`kmeans_max_iterations`,
/// `kmeans_restarts`, `k_max`).
pub const MAX_KMEANS_ITERATIONS: usize = 10_000;
/// See [`MAX_KMEANS_ITERATIONS`].
pub const MAX_KMEANS_RESTARTS: usize = 1_000;
/// See [`MAX_KMEANS_ITERATIONS`].
pub const MAX_K: usize = 1_000;
/// Most candidates checked for local clutter (`[policy] top_n`) and most consecutive failures
/// (`[policy] max_consecutive_failures`).
pub const MAX_POLICY_COUNT: usize = 1_000;
/// Largest median radius in `[gdi]` (`center_depth_radius`, `free_median_radius`), pixels.
pub const MAX_RADIUS_PX: u32 = 100;

/// The parameters a variant starts from, the ones [`Picker::variant`] builds it with
/// ([`PickerConfig::preset`]`(v).params()` without the singulating push).
pub fn variant_params(v: Variant) -> (GdiParams, PolicyParams, PushParams) {
    let p = preset_params(v);
    (p.gdi, p.policy, p.push)
}

/// The presets: the one place the variants' parameters are written down.
fn preset_params(v: Variant) -> PickerParams {
    let gdi = match v {
        Variant::Baseline => GdiParams::baseline(),
        Variant::GraspOptim => GdiParams {
            k_policy: KPolicy::Fixed(10),
            ..crate::grasp_optim_params()
        },
        Variant::GraspOptimAdaptive | Variant::DisperseGrasp | Variant::DisperseGraspPlus => {
            crate::grasp_optim_params()
        }
    };
    let policy = match v {
        Variant::DisperseGrasp => PolicyParams::default(),
        Variant::DisperseGraspPlus => PolicyParams::improved(),
        _ => PolicyParams::grasp_only(),
    };
    PickerParams {
        variant: v,
        gdi,
        policy,
        push: PushParams::default(),
        singulate: crate::push::SingulateParams::default(),
        kmodel: KModel::default(),
    }
}

/// Every parameter of a picker built from a [`PickerConfig`]: the preset's with the overrides
/// merged in and checked.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct PickerParams {
    /// The variant (which components: the k estimator, the push planner).
    pub variant: Variant,
    /// The GDI grasp planner.
    pub gdi: GdiParams,
    /// The decision rule.
    pub policy: PolicyParams,
    /// The freest-point push (every variant but Disperse+Grasp+).
    pub push: PushParams,
    /// The singulating push (Disperse+Grasp+).
    pub singulate: crate::push::SingulateParams,
    /// The object-count regression that sets k (Grasp-optim-adaptive, Disperse+Grasp and
    /// Disperse+Grasp+; the fixed-k variants ignore it): [`KModel::default`], or a model of
    /// your own objects and camera fitted by `dispick fit-k`, whose `kmodel.json` holds the
    /// same keys (`b0`, `b1`, `b2`, `k_max`).
    pub kmodel: KModel,
}

/// Partial overrides of a preset's parameters: the tables of a parameter file (`[gdi]`,
/// `[policy]`, `[push]`, `[singulate]`, `[kmodel]`), each holding only the keys it changes.
#[derive(Clone, Debug, Default, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Overrides {
    /// Keys of [`GdiParams`].
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub gdi: Option<toml::Table>,
    /// Keys of [`PolicyParams`].
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub policy: Option<toml::Table>,
    /// Keys of [`PushParams`].
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub push: Option<toml::Table>,
    /// Keys of [`crate::push::SingulateParams`].
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub singulate: Option<toml::Table>,
    /// Keys of [`KModel`].
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub kmodel: Option<toml::Table>,
}

/// The table names an [`Overrides`] document may hold.
const TABLES: [&str; 5] = ["gdi", "policy", "push", "singulate", "kmodel"];

impl Overrides {
    /// The tables of a parameter file's text. Errors (one line, the caller adds the file): not
    /// TOML, a table other than the four, a table that is not a table.
    pub fn from_toml_str(text: &str) -> Result<Self, String> {
        let doc: toml::Table =
            toml::from_str(text).map_err(|e| format!("not TOML: {}", e.message()))?;
        Self::from_table(&doc)
    }

    /// The tables of a parsed document (for example one built from a Python dict).
    pub fn from_table(doc: &toml::Table) -> Result<Self, String> {
        if let Some(k) = doc.keys().find(|k| !TABLES.contains(&k.as_str())) {
            return Err(format!(
                "unknown table [{k}] (expected [gdi], [policy], [push], [singulate], [kmodel])"
            ));
        }
        let table = |name: &str| -> Result<Option<toml::Table>, String> {
            match doc.get(name) {
                None => Ok(None),
                Some(toml::Value::Table(t)) => Ok(Some(t.clone())),
                Some(_) => Err(format!("`{name}` must be a table")),
            }
        };
        Ok(Overrides {
            gdi: table("gdi")?,
            policy: table("policy")?,
            push: table("push")?,
            singulate: table("singulate")?,
            kmodel: table("kmodel")?,
        })
    }

    /// True when nothing is overridden.
    pub fn is_empty(&self) -> bool {
        self == &Overrides::default()
    }
}

/// What a picker is: a preset (one of the paper's variants, or the project's improved one) and
/// optional overrides of its GDI, policy and push parameters. `dispick plan --config`, every
/// `dispick experiment` and the Python package build pickers from it; [`Picker::variant`] is
/// `PickerConfig::preset(v).build(seed)`.
///
/// Serde: `variant = "disperse-grasp"` and the override tables, e.g. in TOML
///
/// ```
/// use dispick::config::PickerConfig;
///
/// let c: PickerConfig = toml::from_str("variant = \"grasp-optim\"\n[policy]\ntop_n = 3\n").unwrap();
/// let p = c.params()?;
/// assert_eq!((p.policy.top_n, p.variant.name()), (3, "grasp-optim"));
/// assert_eq!(c.build(7)?.params().top_n, 3);
/// let back: PickerConfig = toml::from_str(&toml::to_string(&c).unwrap()).unwrap();
/// assert_eq!(back, c);
/// # Ok::<(), String>(())
/// ```
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PickerConfig {
    /// The preset.
    pub variant: Variant,
    /// Keys of [`GdiParams`] that differ from the preset.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub gdi: Option<toml::Table>,
    /// Keys of [`PolicyParams`] that differ from the preset.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub policy: Option<toml::Table>,
    /// Keys of [`PushParams`] that differ from the preset.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub push: Option<toml::Table>,
    /// Keys of [`crate::push::SingulateParams`] that differ from the preset.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub singulate: Option<toml::Table>,
    /// Keys of [`KModel`] that differ from the preset's.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub kmodel: Option<toml::Table>,
}

impl PickerConfig {
    /// Variant `v` as [`Picker::variant`] builds it.
    pub fn preset(v: Variant) -> Self {
        PickerConfig {
            variant: v,
            gdi: None,
            policy: None,
            push: None,
            singulate: None,
            kmodel: None,
        }
    }

    /// The five presets, in [`Variant::ALL`] order.
    pub fn presets() -> [PickerConfig; 5] {
        Variant::ALL.map(PickerConfig::preset)
    }

    /// Variant `v` with the overrides of a parameter file.
    pub fn with_overrides(v: Variant, o: &Overrides) -> Self {
        PickerConfig {
            variant: v,
            gdi: o.gdi.clone(),
            policy: o.policy.clone(),
            push: o.push.clone(),
            singulate: o.singulate.clone(),
            kmodel: o.kmodel.clone(),
        }
    }

    /// The preset's parameters with the overrides merged in: unknown keys, wrong types and
    /// values outside the bounds of [`check_params`] are errors naming the table and key.
    pub fn params(&self) -> Result<PickerParams, String> {
        let p0 = preset_params(self.variant);
        let value = |t: &Option<toml::Table>| t.clone().map(toml::Value::Table);
        let gdi: GdiParams = override_params(&p0.gdi, value(&self.gdi).as_ref(), "gdi")?;
        let policy: PolicyParams =
            override_params(&p0.policy, value(&self.policy).as_ref(), "policy")?;
        let push: PushParams = override_params(&p0.push, value(&self.push).as_ref(), "push")?;
        check_params(&gdi, &policy, &push).map_err(|e| e.to_string())?;
        let singulate: crate::push::SingulateParams =
            override_params(&p0.singulate, value(&self.singulate).as_ref(), "singulate")?;
        let kmodel: KModel = override_params(&p0.kmodel, value(&self.kmodel).as_ref(), "kmodel")?;
        kmodel
            .validate()
            .map_err(|e| e.within("kmodel").to_string())?;
        at_most("kmodel.k_max", kmodel.k_max, MAX_K).map_err(|e| e.to_string())?;
        Ok(PickerParams {
            variant: self.variant,
            gdi,
            policy,
            push,
            singulate,
            kmodel,
        })
    }

    /// The picker, every random choice seeded from `seed`. Errors: those of
    /// [`PickerConfig::params`] and values the components reject (prefixed with the table).
    pub fn build(&self, seed: u64) -> Result<Picker, String> {
        let p = self.params()?;
        let planner = GdiPlanner::new(p.gdi).map_err(|e| format!("[gdi]: {e}"))?;
        let pusher = FreestPointPush::new(p.push).map_err(|e| format!("[push]: {e}"))?;
        let b = Picker::builder()
            .seed(seed)
            .grasp_planner(planner)
            .push_planner(pusher)
            .policy(p.policy);
        let b = match p.variant {
            Variant::Baseline | Variant::GraspOptim => b.estimator(KEstimator::naive(10)),
            Variant::GraspOptimAdaptive | Variant::DisperseGrasp => {
                b.estimator(KEstimator::regression(p.kmodel))
            }
            Variant::DisperseGraspPlus => {
                b.estimator(KEstimator::regression(p.kmodel)).push_planner(
                    crate::push::SingulatingPush::new(p.singulate)
                        .map_err(|e| format!("[singulate]: {e}"))?,
                )
            }
        };
        b.build().map_err(|e| format!("[policy]: {e}"))
    }
}

/// Overlays `user` onto `base` (both TOML values of the same parameter struct). Tables are merged
/// key by key; an enum written as a one-key table (`lct = { pixels = 18 }`) replaces the default
/// wholesale. A key the defaults do not have is inserted and its path (without the table
/// name) pushed on `added`: it is either an optional field that is `None` by default (absent
/// from the serialised defaults) or unknown, which [`override_params`] tells apart afterwards.
fn merge(base: &mut toml::Value, user: &toml::Value, at: &[String], added: &mut Vec<Vec<String>>) {
    match (base, user) {
        (toml::Value::Table(b), toml::Value::Table(u)) => {
            let all_known = u.keys().all(|k| b.contains_key(k));
            if !all_known && b.len() == 1 && u.len() == 1 {
                b.clear();
                b.extend(u.clone());
                return;
            }
            for (k, uv) in u {
                let mut path = at.to_vec();
                path.push(k.clone());
                match b.get_mut(k) {
                    Some(bv) => merge(bv, uv, &path, added),
                    None => {
                        b.insert(k.clone(), uv.clone());
                        added.push(path);
                    }
                }
            }
        }
        (b, u) => *b = u.clone(),
    }
}

/// Whether the TOML value `v` has the key path `path`.
fn has_path(v: &toml::Value, path: &[String]) -> bool {
    path.iter()
        .try_fold(v, |v, k| v.as_table().and_then(|t| t.get(k)))
        .is_some()
}

/// The parameters `defaults` with the table `user` (the TOML table named `table`) merged over
/// them (tables key by key, unknown keys refused); the result must deserialise as `T`.
pub fn override_params<T>(
    defaults: &T,
    user: Option<&toml::Value>,
    table: &str,
) -> Result<T, String>
where
    T: serde::Serialize + serde::de::DeserializeOwned,
{
    let mut base = toml::Value::try_from(defaults).map_err(|e| format!("[{table}]: {e}"))?;
    if let Some(u) = user {
        if !u.is_table() {
            return Err(format!("`{table}` must be a table"));
        }
        let mut added = Vec::new();
        merge(&mut base, u, &[], &mut added);
        let t: T = base
            .try_into()
            .map_err(|e| format!("[{table}]: {}", e.to_string().trim()))?;
        // A key serde dropped (not a field) is missing from the result serialised again.
        let back = toml::Value::try_from(&t).map_err(|e| format!("[{table}]: {e}"))?;
        if let Some(path) = added.iter().find(|p| !has_path(&back, p)) {
            return Err(format!("unknown parameter `{table}.{}`", path.join(".")));
        }
        return Ok(t);
    }
    base.try_into()
        .map_err(|e| format!("[{table}]: {}", e.to_string().trim()))
}

/// Builds the picker of `variant` with the overrides of `params.toml` text: unknown tables and
/// keys, wrong types, values the libraries reject and values outside the bounds of
/// [`check_params`] are errors (one-line messages naming the table and key; the caller adds the
/// file).
pub fn picker_from_toml_str(variant: Variant, seed: u64, text: &str) -> Result<Picker, String> {
    PickerConfig::with_overrides(variant, &Overrides::from_toml_str(text)?).build(seed)
}

/// [`picker_from_toml_str`] on a parsed document (for example one built from a Python dict).
pub fn picker_from_table(variant: Variant, seed: u64, doc: &toml::Table) -> Result<Picker, String> {
    PickerConfig::with_overrides(variant, &Overrides::from_table(doc)?).build(seed)
}

fn at_most(key: &str, v: usize, max: usize) -> Result<(), crate::core::ParamError> {
    if v > max {
        Err(crate::core::ParamError::new(
            key,
            format!("{v} is more than the {max} accepted"),
        ))
    } else {
        Ok(())
    }
}

/// Checks the bounds of a parameter file's values beyond what the libraries' own `validate`
/// checks: clutter thresholds are scores, so finite and not negative; iteration, restart, cluster
/// and candidate counts and median radii are capped (constants of this module); sample counts at
/// most the pixel cap. The error names the table and key (`policy.t_global`).
pub fn check_params(
    gdi: &GdiParams,
    policy: &PolicyParams,
    push: &PushParams,
) -> Result<(), crate::core::ParamError> {
    for (key, t) in [
        ("policy.t_global", policy.t_global),
        ("policy.t_local", policy.t_local),
    ] {
        if !t.is_finite() || t < 0.0 {
            return Err(crate::core::ParamError::new(
                key,
                format!("a clutter threshold is a score, finite and not negative, got {t}"),
            ));
        }
    }
    at_most("policy.top_n", policy.top_n, MAX_POLICY_COUNT)?;
    at_most(
        "policy.max_consecutive_failures",
        policy.max_consecutive_failures,
        MAX_POLICY_COUNT,
    )?;
    at_most(
        "gdi.kmeans_max_iterations",
        gdi.kmeans_max_iterations,
        MAX_KMEANS_ITERATIONS,
    )?;
    at_most(
        "gdi.kmeans_restarts",
        gdi.kmeans_restarts,
        MAX_KMEANS_RESTARTS,
    )?;
    at_most("gdi.k_max", gdi.k_max, MAX_K)?;
    let px = crate::core::MAX_IMAGE_PIXELS as usize;
    at_most("gdi.max_samples", gdi.max_samples, px)?;
    at_most("gdi.min_samples", gdi.min_samples, px)?;
    for (key, r) in [
        ("gdi.center_depth_radius", gdi.center_depth_radius),
        ("gdi.free_median_radius", gdi.free_median_radius),
    ] {
        at_most(key, r as usize, MAX_RADIUS_PX as usize)?;
    }
    for (key, v) in [
        ("push.free_tolerance_m", push.free_tolerance_m),
        ("push.gap_depth_m", push.gap_depth_m),
        ("push.gap_min_run_m", push.gap_min_run_m),
        ("push.gap_search_m", push.gap_search_m),
        ("push.max_length_m", push.max_length_m),
        ("push.end_margin_m", push.end_margin_m),
        ("push.push_height_m", push.push_height_m),
    ] {
        if !v.is_finite() || !(0.0..=10.0).contains(&v) {
            return Err(crate::core::ParamError::new(
                key,
                format!("expected 0 ..= 10 m, got {v} m"),
            ));
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn config_overrides_merge_into_the_variant_defaults() {
        let (gdi0, _, _) = variant_params(Variant::Baseline);
        let user: toml::Value = toml::from_str(
            "hct_m = 0.03\nlct = { pixels = 18.0 }\ngripper = { max_opening_m = 0.1 }",
        )
        .unwrap();
        let g: GdiParams = override_params(&gdi0, Some(&user), "gdi").unwrap();
        assert_eq!(g.hct_m, 0.03);
        assert_eq!(g.lct, crate::grasp::Lct::Pixels(18.0));
        assert_eq!(g.gripper.max_opening_m, 0.1);
        assert_eq!(g.gripper.finger_width_m, gdi0.gripper.finger_width_m);
        // Baseline's own values survive (fixed k, six angles).
        assert_eq!(g.k_policy, gdi0.k_policy);
        assert_eq!(g.angle_mode, gdi0.angle_mode);
        let typo: toml::Value = toml::from_str("hct = 0.03").unwrap();
        let e = override_params(&gdi0, Some(&typo), "gdi").unwrap_err();
        assert!(e.contains("gdi.hct"), "{e}");
        let wrong: toml::Value = toml::from_str("top_n = \"three\"").unwrap();
        assert!(override_params(&PolicyParams::default(), Some(&wrong), "policy").is_err());
    }

    #[test]
    fn presets_are_the_paper_variants() {
        let p = |v| PickerConfig::preset(v).params().unwrap();
        assert_eq!(p(Variant::Baseline).gdi, GdiParams::baseline());
        assert_eq!(p(Variant::GraspOptim).gdi.k_policy, KPolicy::Fixed(10));
        assert_eq!(
            p(Variant::GraspOptimAdaptive).gdi,
            crate::grasp_optim_params()
        );
        assert_eq!(p(Variant::Baseline).policy, PolicyParams::grasp_only());
        assert_eq!(p(Variant::DisperseGrasp).policy, PolicyParams::default());
        assert_eq!(
            p(Variant::DisperseGraspPlus).policy,
            PolicyParams::improved()
        );
        // Disperse+Grasp+ plans as Grasp-optim-adaptive does (session 21: the centred grasps
        // of session 20 did not carry over to another object set, docs/EXPERIMENTS.md).
        assert_eq!(
            p(Variant::DisperseGraspPlus).gdi,
            crate::grasp_optim_params()
        );
        // The parameter round trip through TOML loses nothing.
        for v in Variant::ALL {
            assert_eq!(p(v), preset_params(v), "{v}");
            let built = PickerConfig::preset(v).build(1).unwrap();
            assert_eq!(built.params(), &preset_params(v).policy, "{v}");
        }
    }

    #[test]
    fn configs_read_and_refuse() {
        let o = Overrides::from_toml_str("[policy]\ntop_n = 3\n[singulate]\n").unwrap();
        let c = PickerConfig::with_overrides(Variant::DisperseGraspPlus, &o);
        assert_eq!(c.params().unwrap().policy.top_n, 3);
        assert!(Overrides::from_toml_str("").unwrap().is_empty());
        let e = Overrides::from_toml_str("[gdj]\nx = 1").unwrap_err();
        assert!(e.contains("unknown table [gdj]"), "{e}");
        let e = Overrides::from_toml_str("gdi = 3").unwrap_err();
        assert!(e.contains("`gdi` must be a table"), "{e}");
        let e = PickerConfig::with_overrides(
            Variant::DisperseGrasp,
            &Overrides::from_toml_str("[policy]\nt_global = -1.0").unwrap(),
        )
        .build(0)
        .unwrap_err();
        assert!(e.contains("policy.t_global"), "{e}");
        let bad: Result<PickerConfig, _> = toml::from_str("variant = \"nope\"");
        assert!(bad.is_err());
        let extra: Result<PickerConfig, _> = toml::from_str("variant = \"baseline\"\n[gdx]\n");
        assert!(extra.is_err());
    }

    #[test]
    fn optional_keys_that_default_to_none_can_be_set_and_unknown_ones_are_refused() {
        let with = |text: &str| {
            PickerConfig::with_overrides(
                Variant::DisperseGrasp,
                &Overrides::from_toml_str(text).unwrap(),
            )
            .params()
        };
        // `clear_gdi` is `None` in the paper's rule, so its defaults do not serialise it.
        let p = with("[policy]\nclear_gdi = 99.0\nrepeat_angle_deg = 30.0").unwrap();
        assert_eq!(p.policy.clear_gdi, Some(99.0));
        assert_eq!(p.policy.repeat_angle_deg, Some(30.0));
        let e = with("[policy]\nclear_gdy = 99.0").unwrap_err();
        assert!(e.contains("unknown parameter `policy.clear_gdy`"), "{e}");
        let e = with("[gdi]\nscreen = { fitted = { deepen_below_slop = 2.0 } }").unwrap_err();
        assert!(
            e.contains("unknown parameter `gdi.screen.fitted.deepen_below_slop`"),
            "{e}"
        );
        let e = with("[policy]\nclear_gdi = \"high\"").unwrap_err();
        assert!(e.contains("[policy]"), "{e}");
    }
}
