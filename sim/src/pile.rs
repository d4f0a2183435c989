//! Seeded heap generation, VGN style: objects are dropped one by one into a temporary box of
//! walls, each allowed to settle, then the box is removed, the heap settles again and objects
//! that ended outside the workspace are rejected (removed).

use crate::error::{Result, check_non_negative, check_positive};
use crate::objects::ObjectSpec;
use crate::scene::{ObjectId, Scene, SceneParams, StaticKind, iso_xyz};
use dispick_core::ParamError;
use nalgebra::{UnitQuaternion, Vector3};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};
use std::sync::Arc;

/// Parameters of a heap.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct PileParams {
    /// Smallest number of objects (inclusive).
    pub count_min: usize,
    /// Largest number of objects (inclusive); N is uniform in `count_min..=count_max`.
    pub count_max: usize,
    /// Drop heights above the table (m), uniform in `[min, max]` (raised above the heap top
    /// when needed so that a new object never starts inside the heap).
    pub drop_height_min_m: f64,
    /// See `drop_height_min_m`.
    pub drop_height_max_m: f64,
    /// Drop positions are uniform in a disc of this radius (m) around `centre`.
    pub disc_radius_m: f64,
    /// Centre of the drop disc (world x, y, m).
    pub centre: [f64; 2],
    /// Inner half size of the temporary box (m).
    pub box_half_m: f64,
    /// Height of the temporary box walls (m).
    pub box_height_m: f64,
    /// An object counts as settled when slower than this (m/s) ...
    pub settle_lin_m_s: f64,
    /// ... and than this (rad/s).
    pub settle_ang_rad_s: f64,
    /// Time cap per dropped object (s).
    pub per_object_cap_s: f64,
    /// Time cap of the final settling after the box is removed (s).
    pub final_cap_s: f64,
    /// Names of the object kinds to draw from (`None`: the library's default mix).
    pub kinds: Option<Vec<String>>,
}

impl Default for PileParams {
    fn default() -> Self {
        Self {
            count_min: 10,
            count_max: 20,
            drop_height_min_m: 0.15,
            drop_height_max_m: 0.40,
            disc_radius_m: 0.10,
            centre: [0.0, 0.0],
            box_half_m: 0.15,
            box_height_m: 0.40,
            settle_lin_m_s: 0.05,
            settle_ang_rad_s: 0.5,
            per_object_cap_s: 0.6,
            final_cap_s: 1.5,
            kinds: None,
        }
    }
}

impl PileParams {
    /// A heap of exactly `n` objects.
    pub fn with_count(n: usize) -> Self {
        Self {
            count_min: n,
            count_max: n,
            ..Self::default()
        }
    }

    /// Check ranges.
    pub fn validate(&self) -> std::result::Result<(), ParamError> {
        if self.count_min > self.count_max {
            return Err(ParamError::new(
                "pile.count_min",
                format!(
                    "must be at most pile.count_max = {}, got {}",
                    self.count_max, self.count_min
                ),
            ));
        }
        if self.count_max > 200 {
            return Err(ParamError::new(
                "pile.count_max",
                format!("must be <= 200, got {}", self.count_max),
            ));
        }
        check_non_negative("pile.drop_height_min_m", self.drop_height_min_m)?;
        check_positive("pile.drop_height_max_m", self.drop_height_max_m)?;
        if self.drop_height_min_m > self.drop_height_max_m {
            return Err(ParamError::new(
                "pile.drop_height_min_m",
                format!(
                    "must be at most pile.drop_height_max_m = {}, got {}",
                    self.drop_height_max_m, self.drop_height_min_m
                ),
            ));
        }
        check_non_negative("pile.disc_radius_m", self.disc_radius_m)?;
        check_positive("pile.box_half_m", self.box_half_m)?;
        check_positive("pile.box_height_m", self.box_height_m)?;
        check_positive("pile.settle_lin_m_s", self.settle_lin_m_s)?;
        check_positive("pile.settle_ang_rad_s", self.settle_ang_rad_s)?;
        check_non_negative("pile.per_object_cap_s", self.per_object_cap_s)?;
        check_non_negative("pile.final_cap_s", self.final_cap_s)?;
        if !self.centre.iter().all(|v| v.is_finite()) {
            return Err(ParamError::new("pile.centre", "must be finite"));
        }
        Ok(())
    }
}

/// What a heap generation did.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct PileReport {
    /// Number of objects drawn (N).
    pub requested: usize,
    /// Objects in the scene afterwards.
    pub placed: Vec<ObjectId>,
    /// Names of the objects rejected because they ended outside the workspace.
    pub rejected: Vec<String>,
    /// Simulated seconds spent.
    pub sim_seconds: f64,
}

/// The object kinds a pile draws from (the default mix, or the named kinds).
pub fn pile_kinds(library: &[ObjectSpec], params: &PileParams) -> Result<Vec<Arc<ObjectSpec>>> {
    let kinds: Vec<Arc<ObjectSpec>> = match &params.kinds {
        None => library
            .iter()
            .filter(|s| s.in_default_mix)
            .cloned()
            .map(Arc::new)
            .collect(),
        Some(names) => names
            .iter()
            .map(|n| {
                library
                    .iter()
                    .find(|s| &s.name == n)
                    .cloned()
                    .map(Arc::new)
                    .ok_or_else(|| {
                        ParamError::new("pile.kinds", format!("unknown object kind `{n}`")).into()
                    })
            })
            .collect::<Result<_>>()?,
    };
    if kinds.is_empty() {
        return Err(ParamError::new("pile.kinds", "no object kinds to draw from").into());
    }
    Ok(kinds)
}

/// Uniformly random rotation from the rng (Shoemake's method).
pub(crate) fn random_rotation(rng: &mut ChaCha8Rng) -> UnitQuaternion<f64> {
    let (u1, u2, u3): (f64, f64, f64) = (rng.r#gen(), rng.r#gen(), rng.r#gen());
    let tau = std::f64::consts::TAU;
    let (a, b) = ((1.0 - u1).sqrt(), u1.sqrt());
    let q = nalgebra::Quaternion::new(
        a * (tau * u2).sin(),
        a * (tau * u2).cos(),
        b * (tau * u3).sin(),
        b * (tau * u3).cos(),
    );
    UnitQuaternion::from_quaternion(q)
}

impl Scene {
    /// Drop a heap into this scene (see the module docs); deterministic for a given seed and scene.
    pub fn drop_pile(
        &mut self,
        pile: &PileParams,
        library: &[ObjectSpec],
        seed: u64,
    ) -> Result<PileReport> {
        pile.validate()?;
        let kinds = pile_kinds(library, pile)?;
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let n = rng.gen_range(pile.count_min..=pile.count_max);
        let t0 = self.time_s();
        self.add_walls(
            StaticKind::PileWall,
            pile.centre,
            pile.box_half_m,
            pile.box_height_m,
            0.02,
            false,
        );
        let before: Vec<ObjectId> = self.object_ids();
        for _ in 0..n {
            let spec = kinds[rng.gen_range(0..kinds.len())].clone();
            let r = pile.disc_radius_m * rng.r#gen::<f64>().sqrt();
            let phi = rng.gen_range(0.0..std::f64::consts::TAU);
            let h = rng.gen_range(pile.drop_height_min_m..=pile.drop_height_max_m);
            let rot = random_rotation(&mut rng);
            let radius = spec.bounding_radius();
            let z = h.max(self.top_height() + radius + 0.01).max(radius + 0.005);
            let (x, y) = (
                pile.centre[0] + r * phi.cos(),
                pile.centre[1] + r * phi.sin(),
            );
            // Keep the whole object inside the box even for large kinds.
            let lim = (pile.box_half_m - radius).max(0.0);
            let (x, y) = (
                x.clamp(pile.centre[0] - lim, pile.centre[0] + lim),
                y.clamp(pile.centre[1] - lim, pile.centre[1] + lim),
            );
            self.add_object(spec, iso_xyz(x, y, z, rot))?;
            self.settle(
                pile.per_object_cap_s,
                pile.settle_lin_m_s,
                pile.settle_ang_rad_s,
            )?;
        }
        self.remove_statics(StaticKind::PileWall);
        self.settle(
            pile.final_cap_s,
            pile.settle_lin_m_s * 0.2,
            pile.settle_ang_rad_s * 0.2,
        )?;
        let mut rejected = Vec::new();
        for id in self.object_ids() {
            if before.contains(&id) {
                continue;
            }
            let p = self.object_pose(id)?.translation.vector;
            if !self.in_workspace(p.x, p.y) || p.z < 0.0 {
                rejected.push(self.remove_object(id)?.name.clone());
            }
        }
        let placed = self
            .object_ids()
            .into_iter()
            .filter(|id| !before.contains(id))
            .collect();
        Ok(PileReport {
            requested: n,
            placed,
            rejected,
            sim_seconds: self.time_s() - t0,
        })
    }
}

/// Build a fresh scene and drop a heap into it.
pub fn generate_pile(
    scene_params: &SceneParams,
    pile: &PileParams,
    library: &[ObjectSpec],
    seed: u64,
) -> Result<(Scene, PileReport)> {
    let mut scene = Scene::new(scene_params.clone())?;
    let report = scene.drop_pile(pile, library, seed)?;
    Ok((scene, report))
}

/// Place one object resting on the table at (x, y), rotated by `yaw` about z, in the spec's own
/// body orientation (lowest point on the table). Returns its id after a short settle.
pub fn place_on_table(
    scene: &mut Scene,
    spec: Arc<ObjectSpec>,
    x: f64,
    y: f64,
    yaw: f64,
) -> Result<ObjectId> {
    let (lo, _) = spec.local_aabb();
    let rot = UnitQuaternion::from_axis_angle(&Vector3::z_axis(), yaw);
    let id = scene.add_object(spec, iso_xyz(x, y, -lo[2] + 0.0005, rot))?;
    Ok(id)
}

/// Seed of heap `index` of a run with `base_seed`: [`dispick_core::mix_seed`] of the base seed
/// (xor a fixed tag) and the index, so that heaps can be generated in any order, in shards, on
/// any machine, and still be the same scenes. [`crate::Simulation::new_heap`] and every
/// experiment (`dispick-eval`) build heap `index` from this seed; it is the function the
/// experiments have always used, so recorded experiment commands reproduce their numbers.
pub fn heap_seed(base_seed: u64, index: u64) -> u64 {
    dispick_core::mix_seed(base_seed ^ HEAP_SEED_TAG, index)
}

/// The tag xor-ed into the base seed of [`heap_seed`] ("heap" in ASCII), which keeps heap seeds
/// apart from a picker's per-step seeds of the same base seed.
const HEAP_SEED_TAG: u64 = 0x6865_6170;

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn heap_seeds_differ() {
        let s: std::collections::BTreeSet<u64> = (0..1000).map(|i| heap_seed(42, i)).collect();
        assert_eq!(s.len(), 1000);
        assert_ne!(heap_seed(1, 0), heap_seed(2, 0));
        assert_eq!(heap_seed(7, 3), heap_seed(7, 3));
        // The values every recorded experiment's heaps were built from (trials.jsonl
        // `heap_seed` of base seed 0): changing the function would change every heap.
        assert_eq!(heap_seed(0, 0), 943_568_118_151_313_614);
        assert_eq!(heap_seed(0, 5), 12_815_185_200_887_392_875);
    }

    #[test]
    fn rotations_are_unit() {
        let mut rng = ChaCha8Rng::seed_from_u64(1);
        for _ in 0..100 {
            let q = random_rotation(&mut rng);
            assert!((q.quaternion().norm() - 1.0).abs() < 1e-12);
        }
    }
}
