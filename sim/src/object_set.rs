//! Object sets read from a folder: URDF files (urdf-rs) and bare OBJ meshes (tobj).
//!
//! [`ObjectSet::from_dir`] walks a folder and its sub-folders. A folder holding `.urdf` files
//! gives one object per URDF; a folder without any gives one object per `.obj` file, scaled and
//! weighed by the folder's `objects.toml` (see [`ObjFileParams`]). The simulator renders what it
//! collides with, so an object's shape is its **collision** geometry: meshes with their `scale`
//! (one convex hull per OBJ `o`/`g` group, or parry's VHACD pieces with
//! [`ObjectSetOptions::decompose`]), boxes, cylinders, spheres and capsules, each at its
//! `origin`. Mass comes from `<inertial><mass>`, friction from the PyBullet extension
//! `<contact><lateral_friction value=".."/>` (default 0.8), the colour from the first visual
//! material's `rgba` (a material given by name resolves to the robot's material of that name).

use crate::error::{Result, SimError};
use crate::objects::{ObjectSpec, Part, PartShape};
use crate::texture::Texture;
use nalgebra::{Isometry3, Point3, Translation3, UnitQuaternion};
use serde::Deserialize;
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

/// Largest URDF or `objects.toml` read, bytes.
pub const MAX_DESCRIPTION_BYTES: u64 = 4 << 20;
/// Most objects in one set.
pub const MAX_OBJECTS: usize = 10_000;
/// Deepest folder nesting walked below the set's folder.
pub const MAX_DEPTH: usize = 8;

/// How [`ObjectSet::from_dir`] turns meshes into convex parts.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct ObjectSetOptions {
    /// Split each mesh group into convex pieces with parry's VHACD (slow; for non-convex
    /// groups) instead of taking its convex hull.
    pub decompose: bool,
}

/// Scale, mass and friction of bare OBJ files: the top level of a folder's `objects.toml`
/// gives the defaults, a table named after a file's stem overrides them for that file:
///
/// ```toml
/// scale = 0.001      # metres per OBJ unit (a mesh in mm)
/// mass_kg = 0.2
/// [bunny]
/// mass_kg = 0.35
/// friction = 0.6
/// colour = [200, 180, 160]
/// ```
#[derive(Clone, Debug, Default, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ObjFileParams {
    /// Metres per OBJ unit (default 1).
    pub scale: Option<f64>,
    /// Mass, kg (required: here or in the defaults).
    pub mass_kg: Option<f64>,
    /// Friction coefficient (default 0.8).
    pub friction: Option<f64>,
    /// sRGB colour (default grey).
    pub colour: Option<[u8; 3]>,
}

#[derive(Clone, Debug, Default)]
struct ObjectsToml {
    defaults: ObjFileParams,
    files: BTreeMap<String, ObjFileParams>,
}

impl ObjectsToml {
    /// The top-level keys are the defaults, each table a file's own values.
    fn parse(text: &str, path: &Path) -> Result<Self> {
        let doc: toml::Table = toml::from_str(text).map_err(|e| file_err(path, e.message()))?;
        let (tables, keys): (toml::Table, toml::Table) =
            doc.into_iter().partition(|(_, v)| v.is_table());
        let defaults = ObjFileParams::deserialize(toml::Value::Table(keys))
            .map_err(|e| file_err(path, e.to_string().trim()))?;
        let mut files = BTreeMap::new();
        for (name, v) in tables {
            let p = ObjFileParams::deserialize(v)
                .map_err(|e| file_err(path, format!("[{name}]: {}", e.to_string().trim())))?;
            files.insert(name, p);
        }
        Ok(ObjectsToml { defaults, files })
    }
}

/// A set of objects heaps are drawn from, with where each came from.
#[derive(Clone, Debug, PartialEq)]
pub struct ObjectSet {
    /// The objects (every one in the default mix), sorted by name.
    pub objects: Vec<ObjectSpec>,
    /// The file each object was read from, same order.
    pub sources: Vec<PathBuf>,
}

fn file_err(path: &Path, message: impl std::fmt::Display) -> SimError {
    SimError::ObjectFile {
        path: path.to_path_buf(),
        message: message.to_string(),
    }
}

fn read_text(path: &Path) -> Result<String> {
    let len = std::fs::metadata(path)
        .map_err(|e| file_err(path, e))?
        .len();
    if len > MAX_DESCRIPTION_BYTES {
        return Err(file_err(
            path,
            format!("{len} bytes, more than the {MAX_DESCRIPTION_BYTES} accepted"),
        ));
    }
    std::fs::read_to_string(path).map_err(|e| file_err(path, e))
}

impl ObjectSet {
    /// Reads every object under `dir` (see the module documentation). Errors name the file and
    /// the element that is wrong; a folder with no object at all is an error.
    pub fn from_dir(dir: impl AsRef<Path>, options: ObjectSetOptions) -> Result<Self> {
        let dir = dir.as_ref();
        if !dir.is_dir() {
            return Err(file_err(dir, "not a folder"));
        }
        let mut found: Vec<(ObjectSpec, PathBuf)> = Vec::new();
        walk(dir, 0, options, &mut found)?;
        if found.is_empty() {
            return Err(file_err(
                dir,
                "no object: expected .urdf files, or .obj files with an objects.toml",
            ));
        }
        found.sort_by(|a, b| a.0.name.cmp(&b.0.name));
        for w in found.windows(2) {
            if w[0].0.name == w[1].0.name {
                return Err(file_err(
                    &w[1].1,
                    format!(
                        "object name `{}` is also the name of {}",
                        w[1].0.name,
                        w[0].1.display()
                    ),
                ));
            }
        }
        let (objects, sources) = found.into_iter().unzip();
        Ok(ObjectSet { objects, sources })
    }

    /// The object specifications (for [`crate::Simulation::with_library`]).
    pub fn into_library(self) -> Vec<ObjectSpec> {
        self.objects
    }
}

fn walk(
    dir: &Path,
    depth: usize,
    options: ObjectSetOptions,
    found: &mut Vec<(ObjectSpec, PathBuf)>,
) -> Result<()> {
    if depth > MAX_DEPTH {
        return Err(file_err(
            dir,
            format!("nested more than {MAX_DEPTH} folders deep"),
        ));
    }
    let mut entries: Vec<PathBuf> = std::fs::read_dir(dir)
        .map_err(|e| file_err(dir, e))?
        .map(|e| e.map(|e| e.path()).map_err(|e| file_err(dir, e)))
        .collect::<Result<_>>()?;
    entries.sort();
    let ext = |p: &Path, e: &str| {
        p.extension()
            .is_some_and(|x| x.to_string_lossy().eq_ignore_ascii_case(e))
    };
    let urdfs: Vec<&PathBuf> = entries
        .iter()
        .filter(|p| p.is_file() && ext(p, "urdf"))
        .collect();
    if urdfs.is_empty() {
        let objs: Vec<&PathBuf> = entries
            .iter()
            .filter(|p| p.is_file() && ext(p, "obj"))
            .collect();
        if !objs.is_empty() {
            let toml_path = dir.join("objects.toml");
            let table: ObjectsToml = if toml_path.exists() {
                ObjectsToml::parse(&read_text(&toml_path)?, &toml_path)?
            } else {
                ObjectsToml::default()
            };
            for obj in objs {
                found.push((bare_obj(obj, &table, &toml_path, options)?, obj.clone()));
            }
        }
    } else {
        for u in urdfs {
            found.push((from_urdf(u, options)?, u.clone()));
        }
    }
    for sub in entries.iter().filter(|p| p.is_dir()) {
        walk(sub, depth + 1, options, found)?;
    }
    if found.len() > MAX_OBJECTS {
        return Err(file_err(dir, format!("more than {MAX_OBJECTS} objects")));
    }
    Ok(())
}

fn stem(path: &Path) -> String {
    path.file_stem()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_default()
}

fn bare_obj(
    obj: &Path,
    table: &ObjectsToml,
    toml_path: &Path,
    options: ObjectSetOptions,
) -> Result<ObjectSpec> {
    let name = stem(obj);
    let own = table.files.get(&name).cloned().unwrap_or_default();
    let d = &table.defaults;
    let scale = own.scale.or(d.scale).unwrap_or(1.0);
    let mass_kg = own.mass_kg.or(d.mass_kg).ok_or_else(|| {
        file_err(
            obj,
            format!(
                "no mass: give `mass_kg` in {} (top level or [{name}])",
                toml_path.display()
            ),
        )
    })?;
    let parts = mesh_parts(obj, [scale; 3], Isometry3::identity(), options)
        .map_err(|e| file_err(obj, e))?;
    let spec = ObjectSpec {
        name,
        parts,
        mass_kg,
        colour: own.colour.or(d.colour).unwrap_or([160, 160, 160]),
        texture: Texture::Plain,
        in_default_mix: true,
        friction: own.friction.or(d.friction).unwrap_or(0.8),
    };
    spec.validate()
        .map_err(|e| file_err(obj, SimError::invalid_object(&spec.name, e)))?;
    Ok(spec)
}

/// The pose of a URDF `<origin xyz rpy>` (rpy: fixed-axis roll, pitch, yaw).
fn pose(p: &urdf_rs::Pose) -> Isometry3<f64> {
    Isometry3::from_parts(
        Translation3::new(p.xyz[0], p.xyz[1], p.xyz[2]),
        UnitQuaternion::from_euler_angles(p.rpy[0], p.rpy[1], p.rpy[2]),
    )
}

/// The file a URDF mesh `filename` names: `package://pkg/rest` and `file://` are resolved
/// against the URDF's folder (and its parent, for `package://` of a folder named `pkg`).
fn mesh_path(urdf: &Path, filename: &str) -> PathBuf {
    let base = urdf.parent().unwrap_or(Path::new("."));
    if let Some(rest) = filename.strip_prefix("file://") {
        let p = Path::new(rest);
        return if p.is_absolute() {
            p.to_path_buf()
        } else {
            base.join(p)
        };
    }
    if let Some(rest) = filename.strip_prefix("package://") {
        let rel = rest.split_once('/').map_or(rest, |(_, r)| r);
        let direct = base.join(rel);
        if direct.exists() {
            return direct;
        }
        return base.parent().unwrap_or(base).join(rest);
    }
    let p = Path::new(filename);
    if p.is_absolute() {
        p.to_path_buf()
    } else {
        base.join(p)
    }
}

/// The convex parts of an OBJ mesh scaled per axis and placed at `at`: one hull per `o`/`g`
/// group, or VHACD pieces.
fn mesh_parts(
    path: &Path,
    scale: [f64; 3],
    at: Isometry3<f64>,
    options: ObjectSetOptions,
) -> std::result::Result<Vec<Part>, String> {
    if !path.is_file() {
        return Err(format!("mesh {} not found", path.display()));
    }
    if !path
        .extension()
        .is_some_and(|e| e.to_string_lossy().eq_ignore_ascii_case("obj"))
    {
        return Err(format!("mesh {}: only OBJ meshes are read", path.display()));
    }
    if scale.iter().any(|s| !(s.is_finite() && *s > 0.0)) {
        return Err(format!("mesh scale {scale:?}: must be positive"));
    }
    let (models, _) = tobj::load_obj(
        path,
        &tobj::LoadOptions {
            triangulate: true,
            single_index: true,
            ..Default::default()
        },
    )
    .map_err(|e| format!("mesh {}: {e}", path.display()))?;
    let mut parts = Vec::new();
    for m in &models {
        let pts: Vec<[f64; 3]> = m
            .mesh
            .positions
            .chunks_exact(3)
            .map(|c| {
                let p = at.transform_point(&Point3::new(
                    c[0] as f64 * scale[0],
                    c[1] as f64 * scale[1],
                    c[2] as f64 * scale[2],
                ));
                [p.x, p.y, p.z]
            })
            .collect();
        if pts.len() < 4 {
            continue;
        }
        if options.decompose {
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
        return Err(format!(
            "mesh {}: no group with 4 or more vertices",
            path.display()
        ));
    }
    Ok(parts)
}

/// `<contact><lateral_friction value=".."/>` of a PyBullet URDF (urdf-rs does not read it).
fn lateral_friction(text: &str) -> Option<std::result::Result<f64, String>> {
    let at = text.find("<lateral_friction")?;
    let tag = &text[at..at + text[at..].find('>')?];
    let v = tag.find("value")?;
    let rest = tag[v + 5..].trim_start().strip_prefix('=')?.trim_start();
    let quote = rest.chars().next()?;
    if quote != '"' && quote != '\'' {
        return Some(Err("<lateral_friction value> is not quoted".into()));
    }
    let body = &rest[1..];
    let end = body.find(quote)?;
    Some(body[..end].trim().parse::<f64>().map_err(|_| {
        format!(
            "<lateral_friction value={:?}> is not a number",
            &body[..end]
        )
    }))
}

fn colour(rgba: &urdf_rs::Vec4) -> [u8; 3] {
    let c = |x: f64| (x.clamp(0.0, 1.0) * 255.0).round() as u8;
    [c(rgba[0]), c(rgba[1]), c(rgba[2])]
}

fn from_urdf(path: &Path, options: ObjectSetOptions) -> Result<ObjectSpec> {
    let text = read_text(path)?;
    let robot = urdf_rs::read_from_string(&text).map_err(|e| file_err(path, e))?;
    let link = match robot.links.as_slice() {
        [l] => l,
        [] => return Err(file_err(path, "no <link>")),
        many => {
            return Err(file_err(
                path,
                format!("{} links: an object is one rigid <link>", many.len()),
            ));
        }
    };
    let at = |what: String| format!("link `{}`: {what}", link.name);
    if link.collision.is_empty() {
        return Err(file_err(path, at("no <collision> geometry".into())));
    }
    let mut parts = Vec::new();
    for (i, c) in link.collision.iter().enumerate() {
        let origin = pose(&c.origin);
        let el = |what: &str| at(format!("<collision> {i} <{what}>"));
        let primitive = |shape: PartShape, what: &str| -> Result<Part> {
            shape
                .validate()
                .map_err(|e| file_err(path, format!("{}: `{}` {}", el(what), e.name, e.reason)))?;
            let mut p = Part::new(shape);
            p.pose = origin;
            Ok(p)
        };
        match &c.geometry {
            urdf_rs::Geometry::Box { size } => parts.push(primitive(
                PartShape::Cuboid {
                    half_extents: [size[0] / 2.0, size[1] / 2.0, size[2] / 2.0],
                },
                "box",
            )?),
            urdf_rs::Geometry::Cylinder { radius, length } => parts.push(primitive(
                PartShape::Cylinder {
                    radius: *radius,
                    half_height: length / 2.0,
                },
                "cylinder",
            )?),
            urdf_rs::Geometry::Capsule { radius, length } => parts.push(primitive(
                PartShape::Capsule {
                    radius: *radius,
                    half_height: length / 2.0,
                },
                "capsule",
            )?),
            urdf_rs::Geometry::Sphere { radius } => {
                parts.push(primitive(PartShape::Ball { radius: *radius }, "sphere")?)
            }
            urdf_rs::Geometry::Mesh { filename, scale } => {
                let s = scale.map_or([1.0; 3], |s| s.0);
                let file = mesh_path(path, filename);
                parts.extend(
                    mesh_parts(&file, s, origin, options)
                        .map_err(|m| file_err(path, format!("{}: {m}", el("mesh"))))?,
                );
            }
        }
    }
    let mass_kg = link.inertial.mass.value;
    if !(mass_kg.is_finite() && mass_kg > 0.0) {
        return Err(file_err(
            path,
            at(format!(
                "<inertial><mass value> must be positive, got {mass_kg} (missing?)"
            )),
        ));
    }
    let friction = match lateral_friction(&text) {
        None => 0.8,
        Some(Ok(f)) if f.is_finite() && f >= 0.0 => f,
        Some(Ok(f)) => {
            return Err(file_err(
                path,
                at(format!("<lateral_friction value> must be >= 0, got {f}")),
            ));
        }
        Some(Err(m)) => return Err(file_err(path, at(m))),
    };
    let named = |name: &str| {
        robot
            .materials
            .iter()
            .find(|m| m.name == name)
            .and_then(|m| m.color.as_ref())
    };
    let rgba = link
        .visual
        .iter()
        .filter_map(|v| v.material.as_ref())
        .find_map(|m| m.color.as_ref().or_else(|| named(&m.name)));
    let name = if robot.name.is_empty() || robot.name.ends_with(".urdf") {
        stem(path)
    } else {
        robot.name.clone()
    };
    let spec = ObjectSpec {
        name,
        parts,
        mass_kg,
        colour: rgba.map_or([160, 160, 160], |c| colour(&c.rgba)),
        texture: Texture::Plain,
        in_default_mix: true,
        friction,
    };
    spec.validate()
        .map_err(|e| file_err(path, SimError::invalid_object(&spec.name, e)))?;
    Ok(spec)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn tmp(name: &str) -> PathBuf {
        let d = std::env::temp_dir().join(format!("dispick-objset-{name}-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&d);
        std::fs::create_dir_all(&d).unwrap();
        d
    }

    const TETRA: &str = "o a\nv 0 0 0\nv 1 0 0\nv 0 1 0\nv 0 0 1\nf 1 2 3\nf 1 2 4\nf 1 3 4\nf 2 3 4\n\
                         o b\nv 2 0 0\nv 3 0 0\nv 2 1 0\nv 2 0 1\nf 5 6 7\nf 5 6 8\nf 5 7 8\nf 6 7 8\n";

    #[test]
    fn urdf_primitives_meshes_origins_mass_friction_colour() {
        let d = tmp("urdf");
        std::fs::write(d.join("t.obj"), TETRA).unwrap();
        std::fs::write(
            d.join("thing.urdf"),
            r#"<?xml version="1.0"?>
<robot name="thing">
  <material name="red"><color rgba="1 0 0 1"/></material>
  <link name="base">
    <contact><lateral_friction value='0.45'/></contact>
    <inertial><mass value="0.25"/><inertia ixx="1" ixy="0" ixz="0" iyy="1" iyz="0" izz="1"/></inertial>
    <visual><geometry><box size="0.1 0.1 0.1"/></geometry><material name="red"/></visual>
    <collision><origin xyz="0 0 0.05" rpy="0 0 0"/><geometry><box size="0.1 0.04 0.02"/></geometry></collision>
    <collision><geometry><cylinder radius="0.02" length="0.1"/></geometry></collision>
    <collision><geometry><sphere radius="0.03"/></geometry></collision>
    <collision><origin xyz="0.1 0 0"/><geometry><mesh filename="t.obj" scale="0.01 0.02 0.03"/></geometry></collision>
  </link>
</robot>"#,
        )
        .unwrap();
        let set = ObjectSet::from_dir(&d, ObjectSetOptions::default()).unwrap();
        assert_eq!(set.objects.len(), 1);
        let o = &set.objects[0];
        assert_eq!(o.name, "thing");
        assert_eq!((o.mass_kg, o.friction, o.colour), (0.25, 0.45, [255, 0, 0]));
        // box, cylinder, sphere and one hull per OBJ group.
        assert_eq!(o.parts.len(), 5);
        assert_eq!(
            o.parts[0].shape,
            PartShape::Cuboid {
                half_extents: [0.05, 0.02, 0.01]
            }
        );
        assert!((o.parts[0].pose.translation.z - 0.05).abs() < 1e-12);
        let PartShape::ConvexHull { points } = &o.parts[4].shape else {
            panic!("{:?}", o.parts[4].shape)
        };
        // Group b's first vertex (2, 0, 0) scaled by (0.01, 0.02, 0.03), then moved by x 0.1.
        assert!((points[0][0] - 0.12).abs() < 1e-9, "{points:?}");
        let PartShape::ConvexHull { points } = &o.parts[3].shape else {
            panic!()
        };
        assert!(
            points.iter().any(|p| (p[2] - 0.03).abs() < 1e-9),
            "{points:?}"
        );
        std::fs::remove_dir_all(&d).unwrap();
    }

    #[test]
    fn bare_obj_with_toml_and_errors_name_file_and_element() {
        let d = tmp("obj");
        std::fs::write(d.join("tet.obj"), TETRA).unwrap();
        let e = ObjectSet::from_dir(&d, ObjectSetOptions::default()).unwrap_err();
        assert!(
            e.to_string().contains("tet.obj") && e.to_string().contains("mass_kg"),
            "{e}"
        );
        std::fs::write(
            d.join("objects.toml"),
            "scale = 0.05\nmass_kg = 0.1\n[tet]\nfriction = 0.3\n",
        )
        .unwrap();
        let set = ObjectSet::from_dir(&d, ObjectSetOptions::default()).unwrap();
        let o = &set.objects[0];
        assert_eq!((o.name.as_str(), o.mass_kg, o.friction), ("tet", 0.1, 0.3));
        let (_, hi) = o.local_aabb();
        assert!((hi[0] - 0.15).abs() < 1e-9, "{hi:?}");
        std::fs::write(d.join("objects.toml"), "scale = 0.05\nmass = 0.1\n").unwrap();
        assert!(ObjectSet::from_dir(&d, ObjectSetOptions::default()).is_err());

        let u = tmp("bad");
        let write = |body: &str| {
            std::fs::write(
                u.join("x.urdf"),
                format!("<robot name=\"x\"><link name=\"l\">{body}</link></robot>"),
            )
            .unwrap()
        };
        let err = || {
            ObjectSet::from_dir(&u, ObjectSetOptions::default())
                .unwrap_err()
                .to_string()
        };
        write(
            "<inertial><mass value=\"0.1\"/><inertia ixx=\"1\" ixy=\"0\" ixz=\"0\" iyy=\"1\" iyz=\"0\" izz=\"1\"/></inertial>",
        );
        assert!(err().contains("no <collision>"), "{}", err());
        write("<collision><geometry><box size=\"0.1 0.1 0.1\"/></geometry></collision>");
        assert!(err().contains("<mass value>"), "{}", err());
        write(
            "<inertial><mass value=\"0.1\"/><inertia ixx=\"1\" ixy=\"0\" ixz=\"0\" iyy=\"1\" iyz=\"0\" izz=\"1\"/></inertial><collision><geometry><mesh filename=\"nope.obj\"/></geometry></collision>",
        );
        let m = err();
        assert!(
            m.contains("x.urdf") && m.contains("<collision> 0 <mesh>") && m.contains("not found"),
            "{m}"
        );
        write(
            "<inertial><mass value=\"0.1\"/><inertia ixx=\"1\" ixy=\"0\" ixz=\"0\" iyy=\"1\" iyz=\"0\" izz=\"1\"/></inertial><collision><geometry><sphere radius=\"-1\"/></geometry></collision>",
        );
        assert!(err().contains("<sphere>"), "{}", err());
        std::fs::remove_dir_all(&d).unwrap();
        std::fs::remove_dir_all(&u).unwrap();
        assert!(ObjectSet::from_dir("/no/such/dir", ObjectSetOptions::default()).is_err());
    }

    #[test]
    fn shared_objects_load() {
        let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../shared/data/objects");
        if !dir.is_dir() {
            eprintln!("skipped: {} is absent", dir.display());
            return;
        }
        let set = ObjectSet::from_dir(&dir, ObjectSetOptions::default()).unwrap();
        assert_eq!(set.objects.len(), 15, "{:?}", set.sources);
        for o in &set.objects {
            let (lo, hi) = o.local_aabb();
            let size: f64 = (0..3).map(|k| hi[k] - lo[k]).fold(0.0, f64::max);
            // Graspable tabletop objects: a few cm to a few tens of cm.
            assert!((0.01..0.5).contains(&size), "{} is {size} m", o.name);
            assert!(o.mass_kg > 0.0);
        }
    }
}
