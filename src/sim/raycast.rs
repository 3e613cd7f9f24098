//! Ray casting into the scene: the only way `sense/` sees the world.
//!
//! [`RayScene`] answers rays with a distance, a normal and a segmentation id — never a pose.
//! [`SceneSnapshot`] is the world's colliders frozen at one instant as world-space primitives;
//! its pinhole cast culls each primitive to the pixels its box covers, so a frame costs about
//! one ray-primitive test per pixel and primitive overlapping it. The leading primitives that
//! belong to fixed bodies (the table first of all, which covers every pixel) are cast once per
//! camera: the world keeps that partial frame ([`PrefixRenders`]), with their poses, and a later
//! frame from the same camera starts from it when the poses are still the same — the same
//! frame to the bit, since the primitives are cast in the same order either way.

use parry3d::math::{Pose as PPose, Vector};
use parry3d::query::Ray as PRay;
use parry3d::shape::SharedShape;

use super::world::{SegmentId, World};
use crate::math::Pose;

/// A ray in the world frame; `dir` need not be unit length (distances are in its units).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Ray {
    /// Start point, metres.
    pub origin: [f32; 3],
    /// Direction.
    pub dir: [f32; 3],
}

/// Where a ray met the scene.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RayHit {
    /// Distance along the ray, in units of its direction's length.
    pub dist: f32,
    /// Unit surface normal at the hit, world frame.
    pub normal: [f32; 3],
    /// The segmentation id of what was hit.
    pub segment: SegmentId,
}

/// A pinhole camera's rays: OpenCV convention (x right, y down, z forward in the camera frame).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PinholeRays {
    /// The camera frame in the world.
    pub world_from_camera: Pose,
    /// Focal lengths in pixels.
    pub fx: f64,
    /// Focal lengths in pixels.
    pub fy: f64,
    /// Principal point in pixels.
    pub cx: f64,
    /// Principal point in pixels.
    pub cy: f64,
    /// Image width in pixels.
    pub width: usize,
    /// Image height in pixels.
    pub height: usize,
    /// Nothing farther than this is seen, metres (along the optical axis).
    pub max_depth: f64,
}

impl PinholeRays {
    /// The ray through the centre of pixel (u, v): its direction has unit z in the camera
    /// frame, so a hit's distance is its depth.
    pub fn ray(&self, u: usize, v: usize) -> Ray {
        let d = nalgebra::Vector3::new((u as f64 + 0.5 - self.cx) / self.fx, (v as f64 + 0.5 - self.cy) / self.fy, 1.0);
        let w = self.world_from_camera.rotation * d;
        let o = self.world_from_camera.translation.vector;
        Ray { origin: [o.x as f32, o.y as f32, o.z as f32], dir: [w.x as f32, w.y as f32, w.z as f32] }
    }
}

/// Something rays can be cast into.
pub trait RayScene {
    /// The nearest hit of `ray` within `max_dist` (in units of the ray's direction).
    fn cast(&self, ray: &Ray, max_dist: f32) -> Option<RayHit>;

    /// One hit per pixel, row-major, into `out` (length `width * height`). The provided method
    /// casts pixel by pixel; implementations may cull.
    fn cast_pinhole(&self, cam: &PinholeRays, out: &mut [Option<RayHit>]) {
        for v in 0..cam.height {
            for u in 0..cam.width {
                out[v * cam.width + u] = self.cast(&cam.ray(u, v), cam.max_depth as f32);
            }
        }
    }
}

/// A primitive's shape; cylinders are cast analytically (parry casts them by GJK, which
/// profiling showed to be half the render time).
enum PrimShape {
    /// Along local y, as rapier's cylinders are.
    Cylinder {
        half_height: f32,
        radius: f32,
    },
    Other(SharedShape),
}

impl PrimShape {
    /// The first hit of a local-frame ray within `max_t`: (t, local normal).
    fn cast(&self, ray: &PRay, max_t: f32) -> Option<(f32, Vector)> {
        match self {
            PrimShape::Other(s) => {
                s.cast_local_ray_and_get_normal(ray, max_t, true).map(|h| (h.time_of_impact, h.normal))
            }
            PrimShape::Cylinder { half_height: h, radius: r } => cast_cylinder(ray, *h, *r, max_t),
        }
    }
}

/// Ray against a solid y-axis cylinder: the side, then the two caps; the nearest hit wins.
fn cast_cylinder(ray: &PRay, h: f32, r: f32, max_t: f32) -> Option<(f32, Vector)> {
    let (o, d) = (ray.origin, ray.dir);
    let mut best: Option<(f32, Vector)> = None;
    let a = d.x * d.x + d.z * d.z;
    if a > 1e-12 {
        let b = o.x * d.x + o.z * d.z;
        let c = o.x * o.x + o.z * o.z - r * r;
        let disc = b * b - a * c;
        if disc >= 0.0 {
            let t = (-b - disc.sqrt()) / a;
            if t >= 0.0 && t < max_t && (o.y + t * d.y).abs() <= h {
                let p = o + d * t;
                best = Some((t, Vector::new(p.x / r, 0.0, p.z / r)));
            }
        }
    }
    if d.y.abs() > 1e-12 {
        for (cap, ny) in [(h, 1.0), (-h, -1.0)] {
            let t = (cap - o.y) / d.y;
            let limit = best.map(|b| b.0).unwrap_or(max_t);
            if t >= 0.0 && t < limit {
                let p = o + d * t;
                if p.x * p.x + p.z * p.z <= r * r {
                    best = Some((t, Vector::new(0.0, ny, 0.0)));
                }
            }
        }
    }
    best
}

struct Prim {
    shape: PrimShape,
    pose: PPose,
    inv: PPose,
    aabb: [[f32; 3]; 2],
    segment: SegmentId,
}

/// The scene's colliders at one instant, in world space, ready for ray casts.
pub struct SceneSnapshot {
    prims: Vec<Prim>,
    /// How many leading primitives belong to fixed bodies.
    fixed_prefix: usize,
    /// The world's partial frames of those, per camera.
    prefix_renders: PrefixRenders,
}

/// A camera's frame after the leading fixed primitives alone, and their poses then.
struct PrefixRender {
    camera: Vec<u64>,
    poses: Vec<PPose>,
    depth: Vec<f32>,
    who: Vec<(u32, Vector)>,
}

/// The partial frames a world keeps, a few cameras' (shared by its snapshots).
#[derive(Clone, Default)]
pub(crate) struct PrefixRenders(std::sync::Arc<std::sync::Mutex<Vec<PrefixRender>>>);

/// At most this many cameras' partial frames are kept.
const PREFIX_RENDERS_KEPT: usize = 6;

impl PinholeRays {
    /// The camera's every number, as bits: two frames share a partial frame only when equal.
    fn key(&self) -> Vec<u64> {
        let t = self.world_from_camera.translation.vector;
        let q = self.world_from_camera.rotation.coords;
        let mut k = vec![self.width as u64, self.height as u64];
        k.extend(
            [self.fx, self.fy, self.cx, self.cy, self.max_depth, t.x, t.y, t.z, q.x, q.y, q.z, q.w].map(f64::to_bits),
        );
        k
    }
}

impl World {
    /// Freezes the colliders' current poses for rendering.
    pub fn snapshot(&self) -> SceneSnapshot {
        let mut prims = Vec::with_capacity(self.physics.colliders.len());
        let mut fixed_prefix = 0;
        for (_, c) in self.physics.colliders.iter() {
            if c.is_sensor() || c.user_data == 0 {
                continue;
            }
            let fixed = c.parent().and_then(|b| self.physics.bodies.get(b)).is_some_and(|b| b.is_fixed());
            if fixed && fixed_prefix == prims.len() {
                fixed_prefix += 1;
            }
            let pose = *c.position();
            let b = c.compute_aabb();
            let shape = match c.shape().as_cylinder() {
                Some(cy) => PrimShape::Cylinder { half_height: cy.half_height, radius: cy.radius },
                None => PrimShape::Other(c.shared_shape().clone()),
            };
            prims.push(Prim {
                shape,
                pose,
                inv: pose.inverse(),
                aabb: [[b.mins.x, b.mins.y, b.mins.z], [b.maxs.x, b.maxs.y, b.maxs.z]],
                segment: SegmentId(c.user_data as u16),
            });
        }
        SceneSnapshot { prims, fixed_prefix, prefix_renders: self.prefix_renders.clone() }
    }
}

impl SceneSnapshot {
    /// Keeps a camera's partial frame after the fixed prefix, the oldest one out when full.
    fn keep_prefix(&self, camera: Vec<u64>, poses: Vec<PPose>, depth: &[f32], who: &[(u32, Vector)]) {
        if let Ok(mut kept) = self.prefix_renders.0.lock() {
            kept.retain(|r| r.camera != camera);
            if kept.len() >= PREFIX_RENDERS_KEPT {
                kept.remove(0);
            }
            kept.push(PrefixRender { camera, poses, depth: depth.to_vec(), who: who.to_vec() });
        }
    }

    fn cast_prim(p: &Prim, origin: Vector, dir: Vector, best: f32) -> Option<(f32, Vector)> {
        let local = PRay::new(p.inv.transform_point(origin), p.inv.rotation * dir);
        p.shape.cast(&local, best)
    }

    /// The pixel rectangle `[u0, u1) x [v0, v1)` a primitive's box can cover.
    fn pixel_rect(p: &Prim, cam: &PinholeRays, cam_from_world: &Pose) -> (usize, usize, usize, usize) {
        let full = (0, cam.width, 0, cam.height);
        let (mut u0, mut u1, mut v0, mut v1) = (f64::INFINITY, f64::NEG_INFINITY, f64::INFINITY, f64::NEG_INFINITY);
        for k in 0..8 {
            let c = [0, 1, 2].map(|i| p.aabb[(k >> i) & 1][i] as f64);
            let q = cam_from_world.transform_point(&nalgebra::Point3::new(c[0], c[1], c[2]));
            if q.z < 1e-3 {
                return full;
            }
            let (u, v) = (cam.fx * q.x / q.z + cam.cx, cam.fy * q.y / q.z + cam.cy);
            u0 = u0.min(u);
            u1 = u1.max(u);
            v0 = v0.min(v);
            v1 = v1.max(v);
        }
        let clamp = |x: f64, hi: usize| x.clamp(0.0, hi as f64) as usize;
        (
            clamp(u0.floor(), cam.width),
            clamp(u1.ceil() + 1.0, cam.width),
            clamp(v0.floor(), cam.height),
            clamp(v1.ceil() + 1.0, cam.height),
        )
    }
}

impl RayScene for SceneSnapshot {
    fn cast(&self, ray: &Ray, max_dist: f32) -> Option<RayHit> {
        let (o, d) = (Vector::from(ray.origin), Vector::from(ray.dir));
        let mut best: Option<(f32, Vector, usize)> = None;
        for (i, p) in self.prims.iter().enumerate() {
            let limit = best.map(|b| b.0).unwrap_or(max_dist);
            if let Some((t, n)) = Self::cast_prim(p, o, d, limit)
                && t < limit
            {
                best = Some((t, n, i));
            }
        }
        best.map(|(t, n, i)| hit(&self.prims[i], t, n))
    }

    fn cast_pinhole(&self, cam: &PinholeRays, out: &mut [Option<RayHit>]) {
        let n = cam.width * cam.height;
        let key = cam.key();
        let poses = || self.prims[..self.fixed_prefix].iter().map(|p| p.pose).collect::<Vec<_>>();
        // The least recently used partial frame is the first to go (a wrist camera's, which
        // moves with the arm, must not push out the fixed cameras').
        let cached = self.prefix_renders.0.lock().ok().and_then(|mut kept| {
            let i = kept
                .iter()
                .position(|r| r.camera == key && r.poses.len() == self.fixed_prefix && r.poses == poses())?;
            let r = kept.remove(i);
            let frame = (r.depth.clone(), r.who.clone());
            kept.push(r);
            Some(frame)
        });
        let (mut depth, mut who, start) = match cached {
            Some((d, w)) if d.len() == n => (d, w, self.fixed_prefix),
            _ => (vec![cam.max_depth as f32; n], vec![(u32::MAX, Vector::ZERO); n], 0),
        };
        let cam_from_world = cam.world_from_camera.inverse();
        let r = cam.world_from_camera.rotation;
        let o = cam.world_from_camera.translation.vector;
        let origin = Vector::new(o.x as f32, o.y as f32, o.z as f32);
        for (pi, p) in self.prims.iter().enumerate().skip(start) {
            if start == 0 && pi == self.fixed_prefix && pi > 0 {
                self.keep_prefix(key.clone(), poses(), &depth, &who);
            }
            let (u0, u1, v0, v1) = Self::pixel_rect(p, cam, &cam_from_world);
            if u0 >= u1 || v0 >= v1 {
                continue;
            }
            let local_origin = p.inv.transform_point(origin);
            // Pixel directions in the primitive's frame: a base and two steps, so the inner loop
            // is additions only.
            let to_local = |v: nalgebra::Vector3<f64>| {
                let w = r * v;
                p.inv.rotation * Vector::new(w.x as f32, w.y as f32, w.z as f32)
            };
            let du = to_local(nalgebra::Vector3::new(1.0 / cam.fx, 0.0, 0.0));
            let dv = to_local(nalgebra::Vector3::new(0.0, 1.0 / cam.fy, 0.0));
            let d00 = to_local(nalgebra::Vector3::new(
                (u0 as f64 + 0.5 - cam.cx) / cam.fx,
                (v0 as f64 + 0.5 - cam.cy) / cam.fy,
                1.0,
            ));
            for v in v0..v1 {
                let row = d00 + dv * (v - v0) as f32;
                for u in u0..u1 {
                    let idx = v * cam.width + u;
                    let dir = row + du * (u - u0) as f32;
                    let ray = PRay::new(local_origin, dir);
                    if let Some((t, normal)) = p.shape.cast(&ray, depth[idx])
                        && t < depth[idx]
                    {
                        depth[idx] = t;
                        who[idx] = (pi as u32, normal);
                    }
                }
            }
        }
        if start == 0 && self.fixed_prefix == self.prims.len() && self.fixed_prefix > 0 {
            self.keep_prefix(key, poses(), &depth, &who);
        }
        for i in 0..n {
            let (pi, nrm) = who[i];
            out[i] = if pi == u32::MAX { None } else { Some(hit(&self.prims[pi as usize], depth[i], nrm)) };
        }
    }
}

fn hit(p: &Prim, t: f32, local_normal: Vector) -> RayHit {
    let n = (p.pose.rotation * local_normal).normalize_or_zero();
    RayHit { dist: t, normal: [n.x, n.y, n.z], segment: p.segment }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{Rng, SeedableRng};

    /// Checks the analytic cylinder geometrically: a hit lies on the surface and the ray is
    /// outside before it; a miss never enters.
    #[test]
    fn analytic_cylinder_hits_the_surface_first() {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(0);
        let (h, r) = (0.07f32, 0.04f32);
        let inside = |p: Vector| p.x * p.x + p.z * p.z < r * r * 0.999 && p.y.abs() < h * 0.999;
        let mut hits = 0;
        for _ in 0..5_000 {
            let o = Vector::new(rng.random_range(-0.3..0.3), rng.random_range(-0.3..0.3), rng.random_range(-0.3..0.3));
            if o.x * o.x + o.z * o.z <= r * r && o.y.abs() <= h {
                continue;
            }
            let target = Vector::new(
                rng.random_range(-0.05..0.05),
                rng.random_range(-0.09..0.09),
                rng.random_range(-0.05..0.05),
            );
            let ray = PRay::new(o, target - o);
            let end = match cast_cylinder(&ray, h, r, 10.0) {
                Some((t, n)) => {
                    hits += 1;
                    let p = ray.point_at(t);
                    let on_side = ((p.x * p.x + p.z * p.z).sqrt() - r).abs() < 1e-4 && p.y.abs() <= h + 1e-4;
                    let on_cap = (p.y.abs() - h).abs() < 1e-4 && p.x * p.x + p.z * p.z <= r * r + 1e-4;
                    assert!(on_side || on_cap, "hit {p:?} is on the surface");
                    assert!((n.length() - 1.0).abs() < 1e-3, "unit normal {n:?}");
                    t
                }
                None => 3.0,
            };
            for k in 0..400 {
                let q = ray.point_at(end * k as f32 / 400.0);
                assert!(!inside(q), "the ray is outside before its first hit: {q:?} at {k}/400 of {end}");
            }
        }
        assert!(hits > 1_000, "many rays aim at the cylinder: {hits}");
    }
}
