//! Exact analytic ray-primitive intersections (f64) used by the camera.
//!
//! All functions work in the primitive's local frame (cylinders and capsules along local z) on a
//! ray `o + t d` and return the first entry with `t > t_min`: parameter, local outward normal and
//! surface texture coordinates. parry's cylinder ray cast returned false hits in a probe of
//! parry3d 0.31, so none of this goes through parry.

use nalgebra::{Point3, Vector3};

/// A ray hit in local coordinates.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LocalHit {
    /// Ray parameter.
    pub t: f64,
    /// Outward unit normal (local frame).
    pub normal: Vector3<f64>,
    /// Texture coordinates (m).
    pub st: [f64; 2],
    /// Face id for textures.
    pub face: u8,
}

/// Planes `n . x <= d` bounding a convex hull.
#[derive(Clone, Debug, PartialEq)]
pub struct HullPlanes {
    /// (unit outward normal, offset).
    pub planes: Vec<(Vector3<f64>, f64)>,
}

/// Convex hull of `points` as planes, plus its volume; `None` when degenerate.
pub fn hull_planes(points: &[[f64; 3]]) -> Option<(HullPlanes, f64)> {
    if points.len() < 4 {
        return None;
    }
    let pts: Vec<rapier3d::math::Vector> = points
        .iter()
        .map(|p| rapier3d::math::Vector::new(p[0] as f32, p[1] as f32, p[2] as f32))
        .collect();
    let poly = rapier3d::parry::shape::ConvexPolyhedron::from_convex_hull(&pts)?;
    let verts = poly.points();
    let adj = poly.vertices_adj_to_face();
    let v64 = |i: u32| {
        let p = verts[i as usize];
        Point3::new(p.x as f64, p.y as f64, p.z as f64)
    };
    let mut planes = Vec::with_capacity(poly.faces().len());
    let mut volume = 0.0;
    for f in poly.faces() {
        let ids = &adj[f.first_vertex_or_edge as usize
            ..(f.first_vertex_or_edge + f.num_vertices_or_edges) as usize];
        if ids.len() < 3 {
            continue;
        }
        // Newell normal in f64 for accuracy.
        let mut n: Vector3<f64> = Vector3::zeros();
        for k in 0..ids.len() {
            let a = v64(ids[k]);
            let b = v64(ids[(k + 1) % ids.len()]);
            n.x += (a.y - b.y) * (a.z + b.z);
            n.y += (a.z - b.z) * (a.x + b.x);
            n.z += (a.x - b.x) * (a.y + b.y);
        }
        let area2 = n.norm();
        if area2 <= 0.0 {
            continue;
        }
        let mut n = n / area2;
        let fnorm = Vector3::new(f.normal.x as f64, f.normal.y as f64, f.normal.z as f64);
        if n.dot(&fnorm) < 0.0 {
            n = -n;
        }
        let d = ids
            .iter()
            .map(|&i| n.dot(&v64(i).coords))
            .fold(f64::NEG_INFINITY, f64::max);
        volume += d * area2 / 2.0 / 3.0;
        planes.push((n, d));
    }
    if planes.len() < 4 || volume.is_nan() || volume <= 0.0 {
        return None;
    }
    Some((HullPlanes { planes }, volume))
}

/// Volume of the convex hull of `points` (None when degenerate).
pub fn hull_volume(points: &[[f64; 3]]) -> Option<f64> {
    // Volume from the planes is relative to the origin; shift by the centroid for robustness.
    let n = points.len() as f64;
    if n < 4.0 {
        return None;
    }
    let mut c = [0.0; 3];
    for p in points {
        for k in 0..3 {
            c[k] += p[k] / n;
        }
    }
    let shifted: Vec<[f64; 3]> = points
        .iter()
        .map(|p| [p[0] - c[0], p[1] - c[1], p[2] - c[2]])
        .collect();
    hull_planes(&shifted).map(|(_, v)| v)
}

/// Ray vs axis-aligned box centred at the origin.
pub fn ray_cuboid(o: &Point3<f64>, d: &Vector3<f64>, h: &[f64; 3], t_min: f64) -> Option<LocalHit> {
    let mut t0 = f64::NEG_INFINITY;
    let mut t1 = f64::INFINITY;
    let mut axis = 0usize;
    let mut sign = 1.0;
    for k in 0..3 {
        if d[k] == 0.0 {
            if o[k].abs() > h[k] {
                return None;
            }
            continue;
        }
        let inv = 1.0 / d[k];
        let (mut a, mut b) = ((-h[k] - o[k]) * inv, (h[k] - o[k]) * inv);
        let mut s = -1.0;
        if a > b {
            std::mem::swap(&mut a, &mut b);
            s = 1.0;
        }
        if a > t0 {
            t0 = a;
            axis = k;
            sign = s;
        }
        t1 = t1.min(b);
        if t0 > t1 {
            return None;
        }
    }
    if t0 <= t_min || !t0.is_finite() {
        return None;
    }
    let p = o + d * t0;
    let mut normal = Vector3::zeros();
    normal[axis] = sign;
    let (i, j) = ((axis + 1) % 3, (axis + 2) % 3);
    Some(LocalHit {
        t: t0,
        normal,
        st: [p[i] + h[i], p[j] + h[j]],
        face: (axis * 2 + (sign > 0.0) as usize) as u8,
    })
}

/// Ray vs ball centred at the origin.
pub fn ray_ball(o: &Point3<f64>, d: &Vector3<f64>, r: f64, t_min: f64) -> Option<LocalHit> {
    let t = ray_sphere_entry(o, d, &Vector3::zeros(), r)?;
    if t <= t_min {
        return None;
    }
    let p = o + d * t;
    let n = p.coords / r;
    Some(LocalHit {
        t,
        normal: n,
        st: [r * n.y.atan2(n.x), r * n.z.clamp(-1.0, 1.0).acos()],
        face: 0,
    })
}

fn ray_sphere_entry(o: &Point3<f64>, d: &Vector3<f64>, c: &Vector3<f64>, r: f64) -> Option<f64> {
    let oc = o.coords - c;
    let a = d.dot(d);
    let b = oc.dot(d);
    let cc = oc.dot(&oc) - r * r;
    let disc = b * b - a * cc;
    if disc < 0.0 || a == 0.0 {
        return None;
    }
    // Numerically stable root: q = -(b + sign(b) sqrt(disc)); roots q/a and cc/q.
    let sq = disc.sqrt();
    let q = -(b + b.signum() * sq);
    let (r1, r2) = if q != 0.0 {
        (q / a, cc / q)
    } else {
        (-b / a, -b / a)
    };
    Some(r1.min(r2))
}

/// Entry/exit of a ray against the infinite cylinder x² + y² = r².
fn infinite_cylinder(o: &Point3<f64>, d: &Vector3<f64>, r: f64) -> Option<(f64, f64)> {
    let a = d.x * d.x + d.y * d.y;
    let c = o.x * o.x + o.y * o.y - r * r;
    if a == 0.0 {
        return if c <= 0.0 {
            Some((f64::NEG_INFINITY, f64::INFINITY))
        } else {
            None
        };
    }
    let b = o.x * d.x + o.y * d.y;
    let disc = b * b - a * c;
    if disc < 0.0 {
        return None;
    }
    let sq = disc.sqrt();
    let q = -(b + if b >= 0.0 { sq } else { -sq });
    let (r1, r2) = if q != 0.0 {
        (q / a, c / q)
    } else {
        (-b / a, -b / a)
    };
    Some((r1.min(r2), r1.max(r2)))
}

/// Ray vs solid cylinder along z (radius r, half height hh).
pub fn ray_cylinder(
    o: &Point3<f64>,
    d: &Vector3<f64>,
    r: f64,
    hh: f64,
    t_min: f64,
) -> Option<LocalHit> {
    let (c0, c1) = infinite_cylinder(o, d, r)?;
    let (z0, z1) = if d.z == 0.0 {
        if o.z.abs() > hh {
            return None;
        }
        (f64::NEG_INFINITY, f64::INFINITY)
    } else {
        let (a, b) = ((-hh - o.z) / d.z, (hh - o.z) / d.z);
        (a.min(b), a.max(b))
    };
    let t0 = c0.max(z0);
    let t1 = c1.min(z1);
    if t0 > t1 || t0 <= t_min || !t0.is_finite() {
        return None;
    }
    let p = o + d * t0;
    if c0 >= z0 {
        let n = Vector3::new(p.x / r, p.y / r, 0.0);
        Some(LocalHit {
            t: t0,
            normal: n,
            st: [r * p.y.atan2(p.x), p.z + hh],
            face: 0,
        })
    } else {
        let s = if d.z < 0.0 { 1.0 } else { -1.0 };
        Some(LocalHit {
            t: t0,
            normal: Vector3::new(0.0, 0.0, s),
            st: [p.x, p.y],
            face: if s > 0.0 { 1 } else { 2 },
        })
    }
}

/// Ray vs capsule along z (segment from -hh to hh, radius r).
pub fn ray_capsule(
    o: &Point3<f64>,
    d: &Vector3<f64>,
    r: f64,
    hh: f64,
    t_min: f64,
) -> Option<LocalHit> {
    let mut best: Option<LocalHit> = None;
    let mut consider = |h: LocalHit| {
        if best.is_none_or(|b| h.t < b.t) {
            best = Some(h);
        }
    };
    if let Some(h) = ray_cylinder(o, d, r, hh, t_min) {
        // Flat caps of the inner cylinder are inside the end balls: keep only side hits.
        if h.face == 0 {
            consider(h);
        }
    }
    for zc in [-hh, hh] {
        let c = Vector3::new(0.0, 0.0, zc);
        if let Some(t) = ray_sphere_entry(o, d, &c, r)
            && t > t_min
        {
            let p = o + d * t;
            let n = (p.coords - c) / r;
            consider(LocalHit {
                t,
                normal: n,
                st: [r * n.y.atan2(n.x), p.z + hh],
                face: 0,
            });
        }
    }
    best
}

/// Ray vs convex hull given by its planes.
pub fn ray_hull(
    o: &Point3<f64>,
    d: &Vector3<f64>,
    hull: &HullPlanes,
    t_min: f64,
) -> Option<LocalHit> {
    let mut t0 = f64::NEG_INFINITY;
    let mut t1 = f64::INFINITY;
    let mut best = 0usize;
    for (i, (n, off)) in hull.planes.iter().enumerate() {
        let denom = n.dot(d);
        let num = off - n.dot(&o.coords);
        if denom == 0.0 {
            if num < 0.0 {
                return None;
            }
            continue;
        }
        let t = num / denom;
        if denom < 0.0 {
            if t > t0 {
                t0 = t;
                best = i;
            }
        } else if t < t1 {
            t1 = t;
        }
        if t0 > t1 {
            return None;
        }
    }
    if t0 <= t_min || !t0.is_finite() {
        return None;
    }
    let p = o + d * t0;
    let n = hull.planes[best].0;
    let k = n.iamax();
    let (i, j) = ((k + 1) % 3, (k + 2) % 3);
    Some(LocalHit {
        t: t0,
        normal: n,
        st: [p[i], p[j]],
        face: best as u8,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn cylinder_top_and_side() {
        let o = Point3::new(0.01, 0.0, 1.0);
        let d = Vector3::new(0.0, 0.0, -1.0);
        let h = ray_cylinder(&o, &d, 0.05, 0.1, 0.0).unwrap();
        assert!((h.t - 0.9).abs() < 1e-12);
        assert_eq!(h.normal, Vector3::new(0.0, 0.0, 1.0));
        let o = Point3::new(1.0, 0.0, 0.0);
        let d = Vector3::new(-1.0, 0.0, 0.0);
        let h = ray_cylinder(&o, &d, 0.05, 0.1, 0.0).unwrap();
        assert!((h.t - 0.95).abs() < 1e-12);
        // A ray passing just outside the radius misses.
        let o = Point3::new(0.0501, 0.0, 1.0);
        assert!(ray_cylinder(&o, &Vector3::new(0.0, 0.0, -1.0), 0.05, 0.1, 0.0).is_none());
    }

    #[test]
    fn hull_cube_matches_cuboid() {
        let mut pts = Vec::new();
        for i in 0..8 {
            pts.push([
                if i & 1 == 0 { -0.5 } else { 0.5 },
                if i & 2 == 0 { -0.25 } else { 0.25 },
                if i & 4 == 0 { -0.125 } else { 0.125 },
            ]);
        }
        let (hull, vol) = hull_planes(&pts).unwrap();
        assert!((vol - 0.125).abs() < 1e-9);
        let o = Point3::new(0.1, 0.05, 2.0);
        let d = Vector3::new(0.01, -0.02, -1.0);
        let a = ray_hull(&o, &d, &hull, 0.0).unwrap();
        let b = ray_cuboid(&o, &d, &[0.5, 0.25, 0.125], 0.0).unwrap();
        assert!((a.t - b.t).abs() < 1e-12);
        assert!((a.normal - b.normal).norm() < 1e-12);
    }

    #[test]
    fn capsule_tip() {
        let o = Point3::new(0.0, 0.0, 1.0);
        let d = Vector3::new(0.0, 0.0, -1.0);
        let h = ray_capsule(&o, &d, 0.02, 0.05, 0.0).unwrap();
        assert!((h.t - (1.0 - 0.07)).abs() < 1e-12);
    }
}
