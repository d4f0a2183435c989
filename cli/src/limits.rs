//! Bounds on command-line and parameter-file values that the libraries accept but that make no
//! sense for a run (a negative clutter threshold, a billion k-means iterations, a 100000 x 100000
//! simulated camera, zero worker threads). Each bound is documented here and in
//! docs/RELIABILITY.md; a value outside it is an error naming the option or the file and key.

use dispick::PolicyParams;
use dispick::grasp::GdiParams;
use dispick::push::PushParams;

/// Most worker threads (`--threads`).
pub const MAX_THREADS: usize = 256;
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

/// Parses and checks `--threads`: 1 ..= [`MAX_THREADS`].
pub fn parse_threads(s: &str) -> Result<usize, String> {
    let n: usize = s
        .trim()
        .parse()
        .map_err(|_| format!("{s:?} is not a whole number of threads"))?;
    if n == 0 || n > MAX_THREADS {
        return Err(format!("{n} threads: expected 1..={MAX_THREADS}"));
    }
    Ok(n)
}

/// Parses and checks `--resolution WxH`: at least 64x48, at most the image caps of
/// dispick-core ([`dispick::core::MAX_IMAGE_SIDE`], [`dispick::core::MAX_IMAGE_PIXELS`]).
pub fn parse_resolution(s: &str) -> Result<(u32, u32), String> {
    let (w, h) = s
        .split_once(['x', 'X'])
        .ok_or_else(|| format!("--resolution {s:?}: expected WxH"))?;
    let w: u32 = w
        .trim()
        .parse()
        .map_err(|_| format!("--resolution {s:?}: bad width"))?;
    let h: u32 = h
        .trim()
        .parse()
        .map_err(|_| format!("--resolution {s:?}: bad height"))?;
    if w < 64 || h < 48 {
        return Err(format!("--resolution {s:?}: at least 64x48"));
    }
    dispick::core::check_image_size(w as u64, h as u64, "the camera")
        .map_err(|m| format!("--resolution {s:?}: {m}"))?;
    Ok((w, h))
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
    let px = dispick::core::MAX_IMAGE_PIXELS as usize;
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

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn threads_and_resolution() {
        assert_eq!(parse_threads("2"), Ok(2));
        assert!(parse_threads("0").is_err());
        assert!(parse_threads("-1").is_err());
        assert!(parse_threads("100000").is_err());
        assert_eq!(parse_resolution("640x480"), Ok((640, 480)));
        let e = parse_resolution("100000x100000").unwrap_err();
        assert!(e.contains("at most"), "{e}");
        assert!(parse_resolution("5000x5000").is_err());
        assert!(parse_resolution("63x48").is_err());
        assert!(parse_resolution("x").is_err());
    }

    #[test]
    fn parameter_bounds() {
        let (g, p, s) = (
            GdiParams::default(),
            PolicyParams::default(),
            PushParams::default(),
        );
        check_params(&g, &p, &s).unwrap();
        let neg = PolicyParams {
            t_global: -1.0,
            ..p
        };
        assert!(
            check_params(&g, &neg, &s)
                .unwrap_err()
                .contains("policy.t_global")
        );
        let iters = GdiParams {
            kmeans_max_iterations: 1_000_000_000,
            ..g
        };
        assert!(
            check_params(&iters, &p, &s)
                .unwrap_err()
                .contains("gdi.kmeans_max_iterations")
        );
    }
}
