//! Bounds on command-line and parameter-file values that the libraries accept but that make no
//! sense for a run (a negative clutter threshold, a billion k-means iterations, a 100000 x 100000
//! simulated camera, zero worker threads). Each bound is documented here and in
//! docs/RELIABILITY.md; a value outside it is an error naming the option or the file and key.

/// Most worker threads (`--threads`).
pub const MAX_THREADS: usize = 256;
pub use dispick::config::{
    MAX_K, MAX_KMEANS_ITERATIONS, MAX_KMEANS_RESTARTS, MAX_POLICY_COUNT, MAX_RADIUS_PX,
    check_params,
};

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

/// Most objects in one simulated heap (`--objects-per-heap`).
pub const MAX_OBJECTS_PER_HEAP: usize = 50;

/// Parses and checks `--objects-per-heap A..B` (inclusive; `A..=B` and a single `N` too):
/// 1 <= A <= B <= [`MAX_OBJECTS_PER_HEAP`].
pub fn parse_objects_per_heap(s: &str) -> Result<(usize, usize), String> {
    let t = s.trim();
    let (a, b) = match t.split_once("..") {
        Some((a, b)) => (a, b.strip_prefix('=').unwrap_or(b)),
        None => (t, t),
    };
    let num = |x: &str| {
        x.trim()
            .parse::<usize>()
            .map_err(|_| format!("{s:?}: expected A..B (whole numbers)"))
    };
    let (a, b) = (num(a)?, num(b)?);
    if a == 0 || a > b || b > MAX_OBJECTS_PER_HEAP {
        return Err(format!(
            "{s:?}: expected 1 <= A <= B <= {MAX_OBJECTS_PER_HEAP}"
        ));
    }
    Ok((a, b))
}

/// Reads `--objects DIR` (URDF and OBJ files, see [`dispick_sim::ObjectSet::from_dir`]) into a
/// heap library.
pub fn load_objects(
    dir: &std::path::Path,
) -> Result<std::sync::Arc<[dispick_sim::ObjectSpec]>, String> {
    dispick_sim::ObjectSet::from_dir(dir, Default::default())
        .map(|s| s.into_library().into())
        .map_err(|e| format!("--objects: {e}"))
}

/// Reads a `--sim-config` TOML file (tables `scene`, `pile`, `gripper`, `camera`; what it leaves
/// out keeps the default) into a checked [`dispick_sim::SimConfig`], with the file's text for
/// the run's manifest. A key the configuration does not have is an error (a typo would
/// otherwise be ignored silently), and so is a value the simulator refuses.
pub fn load_sim_config(path: &std::path::Path) -> Result<(dispick_sim::SimConfig, String), String> {
    let name = format!("--sim-config {}", path.display());
    let text = dispick::core::read_text_capped(path, "simulator configuration")
        .map_err(|e| format!("{name}: {e}"))?;
    let given: toml::Value = toml::from_str(&text).map_err(|e| format!("{name}: {e}"))?;
    let config: dispick_sim::SimConfig =
        toml::from_str(&text).map_err(|e| format!("{name}: {e}"))?;
    let known = toml::Value::try_from(&config).map_err(|e| format!("{name}: {e}"))?;
    if let Some(key) = unknown_key(&given, &known, "") {
        return Err(format!("{name}: unknown setting `{key}`"));
    }
    dispick_sim::Simulation::new(config.clone()).map_err(|e| format!("{name}: {e}"))?;
    Ok((config, text))
}

/// The first key of `given` (a dotted path) that `known` does not have, tables recursively.
/// `known` is the configuration parsed from `given` and written back: every key the
/// configuration understood is in it (set options included), every other one is not.
fn unknown_key(given: &toml::Value, known: &toml::Value, prefix: &str) -> Option<String> {
    let (toml::Value::Table(g), toml::Value::Table(k)) = (given, known) else {
        return None;
    };
    g.iter().find_map(|(key, v)| {
        let path = if prefix.is_empty() {
            key.clone()
        } else {
            format!("{prefix}.{key}")
        };
        match k.get(key) {
            None => Some(path),
            Some(kv) => unknown_key(v, kv, &path),
        }
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use dispick::PolicyParams;
    use dispick::grasp::GdiParams;
    use dispick::push::PushParams;

    #[test]
    fn objects_per_heap() {
        assert_eq!(parse_objects_per_heap("3..8"), Ok((3, 8)));
        assert_eq!(parse_objects_per_heap("3..=8"), Ok((3, 8)));
        assert_eq!(parse_objects_per_heap("5"), Ok((5, 5)));
        for bad in ["0..3", "8..3", "1..51", "a..b", "", "3..", "-1..2"] {
            assert!(parse_objects_per_heap(bad).is_err(), "{bad}");
        }
    }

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
        assert_eq!(
            check_params(&g, &neg, &s).unwrap_err().name,
            "policy.t_global"
        );
        let iters = GdiParams {
            kmeans_max_iterations: 1_000_000_000,
            ..g
        };
        assert_eq!(
            check_params(&iters, &p, &s).unwrap_err().name,
            "gdi.kmeans_max_iterations"
        );
    }
}
