//! Parameter files: the `[gdi]`, `[policy]`, `[push]` and `[singulate]` tables that override a
//! variant's parameters (`dispick plan --config params.toml`, `experiment --config`, the Python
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

/// The parameters a variant starts from: the same as [`Picker::variant`] (the test
/// `background_file_and_config_overrides` checks that an empty params.toml changes nothing).
pub fn variant_params(v: Variant) -> (GdiParams, PolicyParams, PushParams) {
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
    (gdi, policy, PushParams::default())
}

/// Overlays `user` onto `base` (both TOML values of the same parameter struct). Tables are merged
/// key by key; a key the defaults do not have is an error, except for an enum written as a
/// one-key table (`lct = { pixels = 18 }`), which replaces the default wholesale.
fn merge(base: &mut toml::Value, user: &toml::Value, at: &str) -> Result<(), String> {
    match (base, user) {
        (toml::Value::Table(b), toml::Value::Table(u)) => {
            let all_known = u.keys().all(|k| b.contains_key(k));
            if !all_known && b.len() == 1 && u.len() == 1 {
                b.clear();
                b.extend(u.clone());
                return Ok(());
            }
            for (k, uv) in u {
                let path = format!("{at}.{k}");
                match b.get_mut(k) {
                    Some(bv) => merge(bv, uv, &path)?,
                    None => return Err(format!("unknown parameter `{path}`")),
                }
            }
            Ok(())
        }
        (b, u) => {
            *b = u.clone();
            Ok(())
        }
    }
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
        merge(&mut base, u, table)?;
    }
    base.try_into()
        .map_err(|e| format!("[{table}]: {}", e.to_string().trim()))
}

/// Builds the picker of `variant` with the overrides of `params.toml` text: unknown tables and
/// keys, wrong types, values the libraries reject and values outside the bounds of
/// [`check_params`] are errors (one-line messages naming the table and key; the caller adds the
/// file).
pub fn picker_from_toml_str(variant: Variant, seed: u64, text: &str) -> Result<Picker, String> {
    let doc: toml::Table =
        toml::from_str(text).map_err(|e| format!("not TOML: {}", e.message()))?;
    picker_from_table(variant, seed, &doc)
}

/// [`picker_from_toml_str`] on a parsed document (for example one built from a Python dict).
pub fn picker_from_table(variant: Variant, seed: u64, doc: &toml::Table) -> Result<Picker, String> {
    if let Some(k) = doc
        .keys()
        .find(|k| !["gdi", "policy", "push", "singulate"].contains(&k.as_str()))
    {
        return Err(format!(
            "unknown table [{k}] (expected [gdi], [policy], [push], [singulate])"
        ));
    }
    let (gdi0, policy0, push0) = variant_params(variant);
    let gdi: GdiParams = override_params(&gdi0, doc.get("gdi"), "gdi")?;
    let policy: PolicyParams = override_params(&policy0, doc.get("policy"), "policy")?;
    let push: PushParams = override_params(&push0, doc.get("push"), "push")?;
    check_params(&gdi, &policy, &push)?;
    let singulate: crate::push::SingulateParams = override_params(
        &crate::push::SingulateParams::default(),
        doc.get("singulate"),
        "singulate",
    )?;
    let planner = GdiPlanner::new(gdi).map_err(|e| format!("[gdi]: {e}"))?;
    let pusher = FreestPointPush::new(push).map_err(|e| format!("[push]: {e}"))?;
    let b = Picker::builder()
        .seed(seed)
        .grasp_planner(planner)
        .push_planner(pusher)
        .policy(policy);
    let b = match variant {
        Variant::Baseline | Variant::GraspOptim => {
            b.estimator(crate::kestimate::KEstimator::naive(10))
        }
        Variant::GraspOptimAdaptive | Variant::DisperseGrasp => b,
        Variant::DisperseGraspPlus => b.push_planner(
            crate::push::SingulatingPush::new(singulate)
                .map_err(|e| format!("[singulate]: {e}"))?,
        ),
    };
    b.build().map_err(|e| format!("[policy]: {e}"))
}

fn at_most(key: &str, v: usize, max: usize) -> Result<(), String> {
    if v > max {
        Err(format!("`{key}` = {v} is more than the {max} accepted"))
    } else {
        Ok(())
    }
}

/// Checks the bounds of a parameter file's values beyond what the libraries' own `validate`
/// checks: clutter thresholds are scores, so finite and not negative; iteration, restart, cluster
/// and candidate counts and median radii are capped (constants of this module); sample counts at
/// most the pixel cap.
pub fn check_params(
    gdi: &GdiParams,
    policy: &PolicyParams,
    push: &PushParams,
) -> Result<(), String> {
    for (key, t) in [
        ("policy.t_global", policy.t_global),
        ("policy.t_local", policy.t_local),
    ] {
        if !t.is_finite() || t < 0.0 {
            return Err(format!(
                "`{key}` = {t}: a clutter threshold is a score, finite and not negative"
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
            return Err(format!("`{key}` = {v} m: expected 0 ..= 10 m"));
        }
    }
    Ok(())
}
