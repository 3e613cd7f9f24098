//! Where objects go at reset: nominal poses, seeded random offsets, and the checks that they
//! stand on the table, clear of the robot base and of each other.

use rand::Rng;

use super::SimError;
use super::objects;
use super::spec::{ObjectKind, SceneSpec};

/// Radius around the origin kept free for the robot base, metres.
const BASE_CLEARANCE_M: f64 = 0.11;
/// Two footprints may touch by this much before they count as overlapping, metres.
const OVERLAP_TOLERANCE_M: f64 = 1e-4;
/// How many draws `sample_layout` makes before it gives up.
const MAX_DRAWS: usize = 200;

/// Where one object stands: the centre of its outer box (world frame) and its yaw.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Placement {
    /// Centre of the object's outer box, metres.
    pub center: [f64; 3],
    /// Rotation about z, radians.
    pub yaw: f64,
}

/// The poses the file gives, without random offsets.
pub fn nominal_layout(spec: &SceneSpec) -> Vec<Placement> {
    layout_with(spec, |_| ([0.0, 0.0], 0.0))
}

/// Draws offsets within each object's `randomize` ranges until the layout passes
/// [`check_layout`]; objects resting `on` another move with it.
pub fn sample_layout(spec: &SceneSpec, rng: &mut impl Rng) -> Result<Vec<Placement>, SimError> {
    let mut last = None;
    for _ in 0..MAX_DRAWS {
        let offsets: Vec<([f64; 2], f64)> = spec
            .objects
            .iter()
            .map(|o| match &o.randomize {
                Some(r) => {
                    let dx = if r.xy[0] > 0.0 { rng.random_range(-r.xy[0]..=r.xy[0]) } else { 0.0 };
                    let dy = if r.xy[1] > 0.0 { rng.random_range(-r.xy[1]..=r.xy[1]) } else { 0.0 };
                    let dyaw = if r.yaw_deg > 0.0 { rng.random_range(-r.yaw_deg..=r.yaw_deg) } else { 0.0 };
                    ([dx, dy], dyaw.to_radians())
                }
                None => ([0.0, 0.0], 0.0),
            })
            .collect();
        let placed = layout_with(spec, |i| offsets[i]);
        match check_layout(spec, &placed) {
            Ok(()) => return Ok(placed),
            Err(e) => last = Some(e),
        }
    }
    Err(SimError::NoLayout { draws: MAX_DRAWS, last: Box::new(last.expect("at least one draw")) })
}

fn layout_with(spec: &SceneSpec, offset: impl Fn(usize) -> ([f64; 2], f64)) -> Vec<Placement> {
    let mut placed: Vec<Placement> = Vec::with_capacity(spec.objects.len());
    let names: Vec<String> = spec.objects.iter().map(|o| o.display_name()).collect();
    // `on` targets come earlier in the file or are themselves on the table (validate checks it),
    // so two passes place every object.
    let mut done = vec![false; spec.objects.len()];
    for pass in 0..2 {
        for (i, o) in spec.objects.iter().enumerate() {
            if done[i] {
                continue;
            }
            let (d, dyaw) = offset(i);
            let size = o.size();
            let yaw = o.yaw_deg.to_radians() + dyaw;
            let x = o.position[0] + d[0];
            let y = o.position[1] + d[1];
            let z = match (&o.on, o.position.get(2)) {
                (None, Some(&z)) => z,
                (None, None) => 0.5 * size[2],
                (Some(on), _) => {
                    let Some(j) = names.iter().position(|n| n == on) else { continue };
                    if !done[j] {
                        if pass == 0 {
                            continue;
                        }
                        0.5 * size[2]
                    } else {
                        let t = &spec.objects[j];
                        objects::support_height(t, &placed[j]) + 0.5 * size[2]
                    }
                }
            };
            let p = Placement { center: [x, y, z], yaw };
            if placed.len() <= i {
                placed.resize(i + 1, p);
            }
            placed[i] = p;
            done[i] = true;
        }
    }
    placed
}

/// The object's footprint on the table as an axis-aligned rectangle `[xmin, xmax, ymin, ymax]`.
fn footprint(kind: ObjectKind, size: [f64; 3], p: &Placement) -> [f64; 4] {
    let (lo, hi) = objects::local_footprint(kind, size);
    let (s, c) = p.yaw.sin_cos();
    let mut r = [f64::INFINITY, f64::NEG_INFINITY, f64::INFINITY, f64::NEG_INFINITY];
    for (lx, ly) in [(lo[0], lo[1]), (lo[0], hi[1]), (hi[0], lo[1]), (hi[0], hi[1])] {
        let x = p.center[0] + c * lx - s * ly;
        let y = p.center[1] + s * lx + c * ly;
        r = [r[0].min(x), r[1].max(x), r[2].min(y), r[3].max(y)];
    }
    r
}

/// Checks that every object stands on the table, clear of the robot base and of the others
/// (objects resting `on` another are exempt from overlapping it).
pub fn check_layout(spec: &SceneSpec, placed: &[Placement]) -> Result<(), SimError> {
    let err = |i: usize, message: String| SimError::Field {
        file: None,
        field: format!("objects[{i}] ({})", spec.objects[i].display_name()),
        message,
    };
    let t = &spec.table;
    let prints: Vec<[f64; 4]> = spec.objects.iter().zip(placed).map(|(o, p)| footprint(o.kind, o.size(), p)).collect();
    for (i, o) in spec.objects.iter().enumerate() {
        let f = prints[i];
        if f[0] < t.x_range[0] || f[1] > t.x_range[1] || f[2] < t.y_range[0] || f[3] > t.y_range[1] {
            return Err(err(
                i,
                format!(
                    "is off the table: footprint x [{:.3}, {:.3}] y [{:.3}, {:.3}] outside x {:?} y {:?}",
                    f[0], f[1], f[2], f[3], t.x_range, t.y_range
                ),
            ));
        }
        let bottom = placed[i].center[2] - 0.5 * o.size()[2];
        if o.on.is_none() && bottom < -1e-6 {
            return Err(err(i, format!("is below the table top (bottom at z = {bottom:.3})")));
        }
        let (cx, cy) = (0.0f64.clamp(f[0], f[1]), 0.0f64.clamp(f[2], f[3]));
        if (cx * cx + cy * cy).sqrt() < BASE_CLEARANCE_M {
            return Err(err(i, format!("overlaps the robot base (keep {BASE_CLEARANCE_M} m from the origin)")));
        }
    }
    for i in 0..spec.objects.len() {
        for j in (i + 1)..spec.objects.len() {
            let (a, b) = (&spec.objects[i], &spec.objects[j]);
            let related = a.on.as_deref() == Some(b.display_name().as_str())
                || b.on.as_deref() == Some(a.display_name().as_str());
            if related {
                continue;
            }
            let (fa, fb) = (prints[i], prints[j]);
            let xy = fa[0] + OVERLAP_TOLERANCE_M < fb[1]
                && fb[0] + OVERLAP_TOLERANCE_M < fa[1]
                && fa[2] + OVERLAP_TOLERANCE_M < fb[3]
                && fb[2] + OVERLAP_TOLERANCE_M < fa[3];
            let (za, zb) = (z_span(a.size(), &placed[i]), z_span(b.size(), &placed[j]));
            let z = za.0 + OVERLAP_TOLERANCE_M < zb.1 && zb.0 + OVERLAP_TOLERANCE_M < za.1;
            // Flat things stuck to the table may lie under others.
            let flat = matches!(a.kind, ObjectKind::Sticker | ObjectKind::Line)
                || matches!(b.kind, ObjectKind::Sticker | ObjectKind::Line);
            if xy && z && !flat {
                return Err(err(j, format!("overlaps objects[{i}] ({})", a.display_name())));
            }
        }
    }
    Ok(())
}

fn z_span(size: [f64; 3], p: &Placement) -> (f64, f64) {
    (p.center[2] - 0.5 * size[2], p.center[2] + 0.5 * size[2])
}
