//! Object specifications and the YCB-like object library.
//!
//! Objects are rigid bodies made of one or more primitive [`Part`]s (cuboid, cylinder, ball,
//! capsule, convex hull). Cylinders and capsules have their axis along the part's local **z**.
//! Sizes and masses follow the published YCB values (Calli et al. 2015, approximate); see
//! `SIMULATION.md` of the project.

use crate::error::{Result, SimError};
use crate::texture::Texture;
use dispick_core::ParamError;
use nalgebra::{Isometry3, Point3, Translation3, UnitQuaternion, Vector3};
use serde::{Deserialize, Serialize};
use std::path::Path;

/// A primitive shape in its own local frame (axis of cylinders and capsules: local z).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub enum PartShape {
    /// A box with the given half extents.
    Cuboid {
        /// Half extents along local x, y, z (m).
        half_extents: [f64; 3],
    },
    /// A solid cylinder along local z.
    Cylinder {
        /// Radius (m).
        radius: f64,
        /// Half of the height (m).
        half_height: f64,
    },
    /// A sphere.
    Ball {
        /// Radius (m).
        radius: f64,
    },
    /// A capsule along local z: a cylinder of `2 half_height` capped by two half balls.
    Capsule {
        /// Radius (m).
        radius: f64,
        /// Half of the length of the straight segment (m).
        half_height: f64,
    },
    /// The convex hull of a point cloud (local coordinates, m).
    ConvexHull {
        /// The points.
        points: Vec<[f64; 3]>,
    },
}

impl PartShape {
    /// Volume of the shape in m³ (convex hulls: of their hull).
    pub fn volume(&self) -> f64 {
        use std::f64::consts::PI;
        match self {
            PartShape::Cuboid { half_extents: h } => 8.0 * h[0] * h[1] * h[2],
            PartShape::Cylinder {
                radius,
                half_height,
            } => PI * radius * radius * 2.0 * half_height,
            PartShape::Ball { radius } => 4.0 / 3.0 * PI * radius.powi(3),
            PartShape::Capsule {
                radius,
                half_height,
            } => PI * radius * radius * 2.0 * half_height + 4.0 / 3.0 * PI * radius.powi(3),
            PartShape::ConvexHull { points } => crate::raycast::hull_volume(points).unwrap_or(0.0),
        }
    }

    /// Validate the dimensions (finite, positive; hulls must be non-degenerate).
    /// The error names the dimension (`radius`, `half_extents[1]`, `points`).
    pub fn validate(&self) -> std::result::Result<(), ParamError> {
        let pos = ParamError::check_positive;
        match self {
            PartShape::Cuboid { half_extents: h } => {
                for (i, v) in h.iter().enumerate() {
                    pos(&format!("half_extents[{i}]"), *v)?;
                }
                Ok(())
            }
            PartShape::Cylinder {
                radius,
                half_height,
            }
            | PartShape::Capsule {
                radius,
                half_height,
            } => {
                pos("radius", *radius)?;
                pos("half_height", *half_height)
            }
            PartShape::Ball { radius } => pos("radius", *radius),
            PartShape::ConvexHull { points } => {
                if points.iter().flatten().any(|v| !v.is_finite()) {
                    return Err(ParamError::new("points", "hull points must be finite"));
                }
                match crate::raycast::hull_volume(points) {
                    Some(v) if v > 1e-12 => Ok(()),
                    _ => Err(ParamError::new(
                        "points",
                        "convex hull is degenerate (needs >= 4 non-coplanar points)",
                    )),
                }
            }
        }
    }

    /// Local axis-aligned bounding box (min, max).
    pub fn local_aabb(&self) -> ([f64; 3], [f64; 3]) {
        match self {
            PartShape::Cuboid { half_extents: h } => ([-h[0], -h[1], -h[2]], *h),
            PartShape::Cylinder {
                radius: r,
                half_height: hh,
            } => ([-r, -r, -hh], [*r, *r, *hh]),
            PartShape::Ball { radius: r } => ([-r, -r, -r], [*r, *r, *r]),
            PartShape::Capsule {
                radius: r,
                half_height: hh,
            } => ([-r, -r, -hh - r], [*r, *r, hh + r]),
            PartShape::ConvexHull { points } => {
                let mut lo = [f64::INFINITY; 3];
                let mut hi = [f64::NEG_INFINITY; 3];
                for p in points {
                    for k in 0..3 {
                        lo[k] = lo[k].min(p[k]);
                        hi[k] = hi[k].max(p[k]);
                    }
                }
                (lo, hi)
            }
        }
    }
}

/// One primitive of an object, placed in the object's body frame.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Part {
    /// The shape.
    pub shape: PartShape,
    /// Pose of the part in the object's body frame.
    pub pose: Isometry3<f64>,
    /// Colour override for this part (else the object's colour).
    pub colour: Option<[u8; 3]>,
    /// Texture override for this part (else the object's texture).
    pub texture: Option<Texture>,
}

impl Part {
    /// A part at the body origin.
    pub fn new(shape: PartShape) -> Self {
        Self {
            shape,
            pose: Isometry3::identity(),
            colour: None,
            texture: None,
        }
    }

    /// Place the part at `translation` (m) with rotation `axis_angle` (scaled axis, rad).
    pub fn at(mut self, translation: [f64; 3], axis_angle: [f64; 3]) -> Self {
        self.pose = Isometry3::from_parts(
            Translation3::new(translation[0], translation[1], translation[2]),
            UnitQuaternion::from_scaled_axis(Vector3::from(axis_angle)),
        );
        self
    }

    /// Give the part its own colour.
    pub fn coloured(mut self, colour: [u8; 3]) -> Self {
        self.colour = Some(colour);
        self
    }

    /// Give the part its own texture.
    pub fn textured(mut self, texture: Texture) -> Self {
        self.texture = Some(texture);
        self
    }
}

/// A rigid object: parts, mass, appearance.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ObjectSpec {
    /// A unique, human-readable name (`"tomato_soup_can"`).
    pub name: String,
    /// The primitives the object is made of (at least one).
    pub parts: Vec<Part>,
    /// Total mass (kg), spread over the parts in proportion to their volume.
    pub mass_kg: f64,
    /// Base colour (sRGB).
    pub colour: [u8; 3],
    /// Surface texture (label).
    pub texture: Texture,
    /// Whether the default heap mix draws this object.
    pub in_default_mix: bool,
    /// Friction coefficient of its surface.
    pub friction: f64,
}

impl ObjectSpec {
    /// A one-part object with default friction 0.8, in the default mix.
    pub fn single(
        name: &str,
        shape: PartShape,
        mass_kg: f64,
        colour: [u8; 3],
        texture: Texture,
    ) -> Self {
        Self {
            name: name.to_string(),
            parts: vec![Part::new(shape)],
            mass_kg,
            colour,
            texture,
            in_default_mix: true,
            friction: 0.8,
        }
    }

    /// Check the spec: non-empty, valid parts, positive mass and volume. The error names the
    /// field (`mass_kg`, `parts[1].radius`, ...); [`SimError::invalid_object`] adds the
    /// object's name.
    pub fn validate(&self) -> std::result::Result<(), ParamError> {
        if self.parts.is_empty() {
            return Err(ParamError::new(
                "parts",
                "an object needs at least one part",
            ));
        }
        ParamError::check_positive("mass_kg", self.mass_kg)?;
        ParamError::check_non_negative("friction", self.friction)?;
        for (i, p) in self.parts.iter().enumerate() {
            p.shape
                .validate()
                .map_err(|e| e.within(&format!("parts[{i}]")))?;
            let t = p.pose.translation.vector;
            if !(t.iter().all(|v| v.is_finite())
                && p.pose.rotation.coords.iter().all(|v| v.is_finite()))
            {
                return Err(ParamError::new(
                    format!("parts[{i}].pose"),
                    "must be finite",
                ));
            }
        }
        Ok(())
    }

    /// Total volume of the parts (m³; overlaps counted twice).
    pub fn volume(&self) -> f64 {
        self.parts.iter().map(|p| p.shape.volume()).sum()
    }

    /// Axis-aligned bounding box of the object in its body frame (min, max).
    pub fn local_aabb(&self) -> ([f64; 3], [f64; 3]) {
        let mut lo = [f64::INFINITY; 3];
        let mut hi = [f64::NEG_INFINITY; 3];
        for p in &self.parts {
            let (a, b) = p.shape.local_aabb();
            for corner in 0..8 {
                let c = Point3::new(
                    if corner & 1 == 0 { a[0] } else { b[0] },
                    if corner & 2 == 0 { a[1] } else { b[1] },
                    if corner & 4 == 0 { a[2] } else { b[2] },
                );
                let w = p.pose * c;
                for k in 0..3 {
                    lo[k] = lo[k].min(w[k]);
                    hi[k] = hi[k].max(w[k]);
                }
            }
        }
        (lo, hi)
    }

    /// Radius of a sphere around the body origin that contains the object.
    pub fn bounding_radius(&self) -> f64 {
        let (lo, hi) = self.local_aabb();
        (0..3)
            .map(|k| lo[k].abs().max(hi[k].abs()).powi(2))
            .sum::<f64>()
            .sqrt()
    }

    /// Load an OBJ mesh (all its models) as one object: each model becomes the convex hull of its
    /// vertices (`decompose = false`), or, when `decompose` is true, each model is split into
    /// convex pieces by parry's VHACD decomposition. `scale` multiplies the coordinates (e.g.
    /// 0.001 for meshes in mm).
    pub fn from_obj(
        name: &str,
        path: &Path,
        scale: f64,
        mass_kg: f64,
        colour: [u8; 3],
        decompose: bool,
    ) -> Result<Self> {
        let mesh_err = |message: String| SimError::Mesh {
            path: path.to_path_buf(),
            message,
        };
        if !(scale.is_finite() && scale > 0.0) {
            return Err(ParamError::new(
                "scale",
                format!("OBJ scale must be positive, got {scale}"),
            )
            .into());
        }
        let (models, _) = tobj::load_obj(
            path,
            &tobj::LoadOptions {
                triangulate: true,
                single_index: true,
                ..Default::default()
            },
        )
        .map_err(|e| mesh_err(e.to_string()))?;
        let mut parts = Vec::new();
        for m in &models {
            let pos = &m.mesh.positions;
            if pos.len() < 12 {
                continue;
            }
            let pts: Vec<[f64; 3]> = pos
                .chunks_exact(3)
                .map(|c| {
                    [
                        c[0] as f64 * scale,
                        c[1] as f64 * scale,
                        c[2] as f64 * scale,
                    ]
                })
                .collect();
            if decompose {
                let verts: Vec<rapier3d::math::Vector> = pts
                    .iter()
                    .map(|p| rapier3d::math::Vector::new(p[0] as f32, p[1] as f32, p[2] as f32))
                    .collect();
                let idx: Vec<[u32; 3]> = m
                    .mesh
                    .indices
                    .chunks_exact(3)
                    .map(|c| [c[0], c[1], c[2]])
                    .collect();
                let shape = rapier3d::prelude::SharedShape::convex_decomposition(&verts, &idx);
                if let Some(compound) = shape.as_compound() {
                    for (pose, s) in compound.shapes() {
                        if let Some(poly) = s.as_convex_polyhedron() {
                            let hull: Vec<[f64; 3]> = poly
                                .points()
                                .iter()
                                .map(|p| {
                                    let w = pose.transform_point(*p);
                                    [w.x as f64, w.y as f64, w.z as f64]
                                })
                                .collect();
                            parts.push(Part::new(PartShape::ConvexHull { points: hull }));
                        }
                    }
                }
            } else {
                parts.push(Part::new(PartShape::ConvexHull { points: pts }));
            }
        }
        if parts.is_empty() {
            return Err(mesh_err("no usable geometry (need >= 4 vertices)".into()));
        }
        let spec = ObjectSpec {
            name: name.to_string(),
            parts,
            mass_kg,
            colour,
            texture: Texture::Plain,
            in_default_mix: true,
            friction: 0.8,
        };
        spec.validate()
            .map_err(|e| SimError::invalid_object(&spec.name, e))?;
        Ok(spec)
    }
}

const MM: f64 = 0.001;
const G: f64 = 0.001;

fn cuboid(x_mm: f64, y_mm: f64, z_mm: f64) -> PartShape {
    PartShape::Cuboid {
        half_extents: [x_mm * MM / 2.0, y_mm * MM / 2.0, z_mm * MM / 2.0],
    }
}
fn cylinder(d_mm: f64, h_mm: f64) -> PartShape {
    PartShape::Cylinder {
        radius: d_mm * MM / 2.0,
        half_height: h_mm * MM / 2.0,
    }
}
fn ball(d_mm: f64) -> PartShape {
    PartShape::Ball {
        radius: d_mm * MM / 2.0,
    }
}
/// Capsule of diameter `d` and total length `l` (caps included).
fn capsule(d_mm: f64, l_mm: f64) -> PartShape {
    PartShape::Capsule {
        radius: d_mm * MM / 2.0,
        half_height: ((l_mm - d_mm) * MM / 2.0).max(1e-4),
    }
}
fn ellipsoid_hull(dx_mm: f64, dy_mm: f64, dz_mm: f64) -> PartShape {
    let mut points = Vec::new();
    let (n_lat, n_lon) = (8, 16);
    for i in 0..=n_lat {
        let th = std::f64::consts::PI * i as f64 / n_lat as f64;
        for j in 0..n_lon {
            let ph = 2.0 * std::f64::consts::PI * j as f64 / n_lon as f64;
            points.push([
                dx_mm * MM / 2.0 * th.sin() * ph.cos(),
                dy_mm * MM / 2.0 * th.sin() * ph.sin(),
                dz_mm * MM / 2.0 * th.cos(),
            ]);
            if i == 0 || i == n_lat {
                break;
            }
        }
    }
    PartShape::ConvexHull { points }
}
/// Frustum-like hull between two horizontal ellipses/rectangles (rounded bottle, bowl).
fn frustum_hull(bottom: (f64, f64), top: (f64, f64), h_mm: f64, segments: usize) -> PartShape {
    let mut points = Vec::new();
    for (z, (a, b)) in [(-h_mm / 2.0, bottom), (h_mm / 2.0, top)] {
        for j in 0..segments {
            let ph = 2.0 * std::f64::consts::PI * j as f64 / segments as f64;
            points.push([a * MM / 2.0 * ph.cos(), b * MM / 2.0 * ph.sin(), z * MM]);
        }
    }
    PartShape::ConvexHull { points }
}

/// The YCB-like object library (28 kinds; see `SIMULATION.md`). Objects whose smallest resting
/// horizontal extent does not fit the default 0.15 m opening (cracker box, bowl) are in the
/// library but not in the default mix.
pub fn ycb_library() -> Vec<ObjectSpec> {
    use Texture as T;
    let mut lib = Vec::new();
    let mut add = |name: &str,
                   parts: Vec<Part>,
                   mass_g: f64,
                   colour: [u8; 3],
                   texture: Texture,
                   default: bool| {
        lib.push(ObjectSpec {
            name: name.to_string(),
            parts,
            mass_kg: mass_g * G,
            colour,
            texture,
            in_default_mix: default,
            friction: 0.8,
        });
    };
    let p = Part::new;
    let can_label = |c: [[u8; 3]; 3], period: f64| T::Bands {
        colours: c.to_vec(),
        period_m: period,
    };
    add(
        "master_chef_can",
        vec![p(cylinder(102.0, 139.0))],
        414.0,
        [40, 80, 170],
        can_label([[40, 80, 170], [230, 200, 60], [40, 80, 170]], 0.023),
        true,
    );
    add(
        "cracker_box",
        vec![p(cuboid(60.0, 158.0, 210.0))],
        411.0,
        [200, 30, 30],
        T::Blocks {
            colours: vec![
                [200, 30, 30],
                [250, 220, 60],
                [240, 240, 240],
                [150, 20, 20],
            ],
            cell_m: 0.035,
        },
        false,
    );
    add(
        "sugar_box",
        vec![p(cuboid(38.0, 89.0, 175.0))],
        514.0,
        [235, 220, 90],
        T::Blocks {
            colours: vec![[235, 220, 90], [250, 250, 245], [60, 120, 200]],
            cell_m: 0.03,
        },
        true,
    );
    add(
        "tomato_soup_can",
        vec![p(cylinder(66.0, 101.0))],
        349.0,
        [200, 35, 35],
        can_label([[200, 35, 35], [245, 245, 240], [220, 180, 60]], 0.017),
        true,
    );
    add(
        "mustard_bottle",
        vec![
            p(frustum_hull((50.0, 85.0), (44.0, 70.0), 150.0, 16))
                .at([0.0, 0.0, -0.0125], [0.0; 3]),
            p(cylinder(24.0, 25.0))
                .at([0.0, 0.0, 0.075], [0.0; 3])
                .coloured([220, 60, 40]),
        ],
        603.0,
        [245, 210, 20],
        T::Stripes {
            colours: vec![[245, 210, 20], [250, 240, 120]],
            period_m: 0.03,
            angle_rad: 0.4,
        },
        true,
    );
    add(
        "tuna_fish_can",
        vec![p(cylinder(85.0, 33.0))],
        171.0,
        [120, 130, 160],
        can_label([[120, 130, 160], [230, 230, 240], [30, 60, 140]], 0.011),
        true,
    );
    add(
        "pudding_box",
        vec![p(cuboid(35.0, 110.0, 89.0))],
        187.0,
        [140, 80, 40],
        T::Blocks {
            colours: vec![[140, 80, 40], [240, 230, 210], [200, 40, 40]],
            cell_m: 0.025,
        },
        true,
    );
    add(
        "gelatin_box",
        vec![p(cuboid(28.0, 85.0, 73.0))],
        97.0,
        [210, 40, 60],
        T::Blocks {
            colours: vec![[210, 40, 60], [250, 250, 250], [250, 160, 180]],
            cell_m: 0.02,
        },
        true,
    );
    add(
        "potted_meat_can",
        vec![p(cuboid(50.0, 97.0, 82.0))],
        370.0,
        [40, 70, 150],
        T::Stripes {
            colours: vec![[40, 70, 150], [230, 200, 60], [200, 40, 40]],
            period_m: 0.02,
            angle_rad: 0.0,
        },
        true,
    );
    // Banana: three capsules on an arc, total length ~190 mm.
    add(
        "banana",
        vec![
            p(capsule(36.0, 80.0)).at(
                [0.0, -0.060, 0.012],
                [std::f64::consts::FRAC_PI_2 - 0.42, 0.0, 0.0],
            ),
            p(capsule(36.0, 80.0)).at([0.0, 0.0, 0.0], [std::f64::consts::FRAC_PI_2, 0.0, 0.0]),
            p(capsule(36.0, 80.0)).at(
                [0.0, 0.060, 0.012],
                [std::f64::consts::FRAC_PI_2 + 0.42, 0.0, 0.0],
            ),
        ],
        66.0,
        [240, 210, 50],
        T::Plain,
        true,
    );
    add(
        "apple",
        vec![p(ball(75.0))],
        68.0,
        [190, 30, 30],
        T::Plain,
        true,
    );
    add(
        "orange",
        vec![p(ball(73.0))],
        47.0,
        [245, 140, 20],
        T::Plain,
        true,
    );
    add(
        "peach",
        vec![p(ball(59.0))],
        33.0,
        [250, 170, 110],
        T::Plain,
        true,
    );
    add(
        "plum",
        vec![p(ball(52.0))],
        25.0,
        [110, 30, 90],
        T::Plain,
        true,
    );
    add(
        "lemon",
        vec![p(ellipsoid_hull(54.0, 54.0, 68.0))],
        29.0,
        [250, 235, 60],
        T::Plain,
        true,
    );
    // Mug: body + a handle of three thin boxes.
    add(
        "mug",
        vec![
            p(cylinder(80.0, 82.0)),
            p(cuboid(30.0, 10.0, 8.0)).at([0.052, 0.0, 0.025], [0.0; 3]),
            p(cuboid(8.0, 10.0, 58.0)).at([0.063, 0.0, 0.0], [0.0; 3]),
            p(cuboid(30.0, 10.0, 8.0)).at([0.052, 0.0, -0.025], [0.0; 3]),
        ],
        118.0,
        [190, 40, 40],
        T::Plain,
        true,
    );
    add(
        "bowl",
        vec![p(frustum_hull((80.0, 80.0), (159.0, 159.0), 53.0, 24))],
        147.0,
        [200, 30, 30],
        T::Plain,
        false,
    );
    add(
        "sponge",
        vec![
            p(cuboid(72.0, 114.0, 10.0)).at([0.0, 0.0, -0.002], [0.0; 3]),
            p(cuboid(72.0, 114.0, 4.0))
                .at([0.0, 0.0, 0.005], [0.0; 3])
                .coloured([40, 150, 60]),
        ],
        6.0,
        [240, 220, 60],
        T::Plain,
        true,
    );
    add(
        "wood_block",
        vec![p(cuboid(85.0, 85.0, 200.0))],
        729.0,
        [200, 160, 110],
        T::Stripes {
            colours: vec![[200, 160, 110], [185, 140, 95]],
            period_m: 0.008,
            angle_rad: 0.05,
        },
        true,
    );
    add(
        "foam_brick",
        vec![p(cuboid(50.0, 75.0, 50.0))],
        28.0,
        [210, 50, 40],
        T::Plain,
        true,
    );
    add(
        "large_marker",
        vec![
            p(capsule(18.0, 121.0)),
            p(cylinder(19.0, 30.0))
                .at([0.0, 0.0, 0.040], [0.0; 3])
                .coloured([30, 30, 30]),
        ],
        16.0,
        [240, 240, 240],
        T::Plain,
        true,
    );
    add(
        "tennis_ball",
        vec![p(ball(64.0))],
        58.0,
        [200, 230, 40],
        T::Plain,
        true,
    );
    add(
        "racquetball",
        vec![p(ball(55.0))],
        41.0,
        [40, 90, 220],
        T::Plain,
        true,
    );
    add(
        "golf_ball",
        vec![p(ball(43.0))],
        46.0,
        [245, 245, 245],
        T::Plain,
        true,
    );
    add(
        "rubiks_cube",
        vec![p(cuboid(57.0, 57.0, 57.0))],
        252.0,
        [250, 250, 250],
        T::Blocks {
            colours: vec![
                [220, 30, 30],
                [30, 160, 60],
                [30, 60, 200],
                [250, 220, 30],
                [250, 130, 20],
                [250, 250, 250],
            ],
            cell_m: 0.019,
        },
        true,
    );
    add(
        "scissors",
        vec![
            p(cuboid(100.0, 16.0, 8.0))
                .at([0.045, 0.0, 0.0], [0.0; 3])
                .coloured([190, 190, 200]),
            p(cuboid(90.0, 40.0, 10.0)).at([-0.050, 0.0, 0.0], [0.0; 3]),
        ],
        82.0,
        [30, 70, 180],
        T::Plain,
        true,
    );
    add(
        "screwdriver",
        vec![
            p(capsule(32.0, 100.0)).at([-0.045, 0.0, 0.0], [0.0, std::f64::consts::FRAC_PI_2, 0.0]),
            p(capsule(7.0, 110.0))
                .at([0.055, 0.0, 0.0], [0.0, std::f64::consts::FRAC_PI_2, 0.0])
                .coloured([180, 180, 190]),
        ],
        98.0,
        [230, 120, 20],
        T::Stripes {
            colours: vec![[230, 120, 20], [30, 30, 30]],
            period_m: 0.02,
            angle_rad: 0.0,
        },
        true,
    );
    add(
        "clamp",
        vec![
            p(cuboid(120.0, 20.0, 25.0)).at([0.0, 0.0, 0.0], [0.0; 3]),
            p(cuboid(20.0, 90.0, 25.0)).at([-0.050, 0.045, 0.0], [0.0; 3]),
            p(cuboid(20.0, 60.0, 25.0))
                .at([0.050, 0.030, 0.0], [0.0; 3])
                .coloured([40, 40, 40]),
        ],
        100.0,
        [250, 130, 20],
        T::Plain,
        true,
    );
    lib
}
