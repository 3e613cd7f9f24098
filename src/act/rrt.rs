//! RRT-Connect in joint space over an `is_free` closure and a seeded RNG; it knows no robot.
//! Start and goal are checked first; the path is shortcut (seeded) before it is returned.

use rand::Rng;

/// Planner settings.
#[derive(Clone, Copy, Debug)]
pub struct RrtParams {
    /// Longest extension, in the max-norm of joint space (radians).
    pub step: f64,
    /// Edges are checked at this spacing (radians).
    pub resolution: f64,
    /// Samples before giving up.
    pub max_samples: usize,
    /// Random shortcut attempts on the found path.
    pub shortcut_tries: usize,
}

impl Default for RrtParams {
    fn default() -> Self {
        RrtParams { step: 0.3, resolution: 0.03, max_samples: 20_000, shortcut_tries: 60 }
    }
}

/// Why planning failed.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum RrtError {
    /// The start configuration collides.
    #[error("the start configuration is in collision")]
    StartInCollision,
    /// The goal configuration collides.
    #[error("the goal configuration is in collision")]
    GoalInCollision,
    /// No path within the sample budget.
    #[error("no path after {samples} samples")]
    NotFound {
        /// Samples drawn.
        samples: usize,
    },
}

struct Tree<const N: usize> {
    q: Vec<[f64; N]>,
    parent: Vec<usize>,
}

enum Extend {
    Trapped,
    Advanced(usize),
    Reached(usize),
}

fn dist<const N: usize>(a: &[f64; N], b: &[f64; N]) -> f64 {
    (0..N).map(|i| (a[i] - b[i]).abs()).fold(0.0, f64::max)
}

/// Whether the straight joint-space segment a→b is free, checked every `resolution`.
pub fn edge_free<const N: usize>(
    a: &[f64; N],
    b: &[f64; N],
    resolution: f64,
    is_free: &mut impl FnMut(&[f64; N]) -> bool,
) -> bool {
    let n = (dist(a, b) / resolution).ceil().max(1.0) as usize;
    (1..=n).all(|k| {
        let t = k as f64 / n as f64;
        let q: [f64; N] = std::array::from_fn(|i| a[i] + t * (b[i] - a[i]));
        is_free(&q)
    })
}

impl<const N: usize> Tree<N> {
    fn nearest(&self, q: &[f64; N]) -> usize {
        let mut best = (0, f64::INFINITY);
        for (i, p) in self.q.iter().enumerate() {
            let d: f64 = (0..N).map(|k| (p[k] - q[k]).powi(2)).sum();
            if d < best.1 {
                best = (i, d);
            }
        }
        best.0
    }

    fn extend(&mut self, target: &[f64; N], p: &RrtParams, is_free: &mut impl FnMut(&[f64; N]) -> bool) -> Extend {
        let near = self.nearest(target);
        let from = self.q[near];
        let d = dist(&from, target);
        let (new, reached) = if d <= p.step {
            (*target, true)
        } else {
            let t = p.step / d;
            (std::array::from_fn(|i| from[i] + t * (target[i] - from[i])), false)
        };
        if !edge_free(&from, &new, p.resolution, is_free) {
            return Extend::Trapped;
        }
        self.q.push(new);
        self.parent.push(near);
        let id = self.q.len() - 1;
        if reached { Extend::Reached(id) } else { Extend::Advanced(id) }
    }

    fn path_to_root(&self, mut i: usize) -> Vec<[f64; N]> {
        let mut v = vec![self.q[i]];
        while i != 0 {
            i = self.parent[i];
            v.push(self.q[i]);
        }
        v
    }
}

/// Plans from `start` to `goal` within the box `[lower, upper]`.
pub fn rrt_connect<const N: usize, R: Rng>(
    start: [f64; N],
    goal: [f64; N],
    lower: [f64; N],
    upper: [f64; N],
    p: &RrtParams,
    rng: &mut R,
    mut is_free: impl FnMut(&[f64; N]) -> bool,
) -> Result<Vec<[f64; N]>, RrtError> {
    if !is_free(&start) {
        return Err(RrtError::StartInCollision);
    }
    if !is_free(&goal) {
        return Err(RrtError::GoalInCollision);
    }
    if edge_free(&start, &goal, p.resolution, &mut is_free) {
        return Ok(vec![start, goal]);
    }
    let mut a = Tree { q: vec![start], parent: vec![0] };
    let mut b = Tree { q: vec![goal], parent: vec![0] };
    let mut a_is_start = true;
    for _ in 0..p.max_samples {
        let sample: [f64; N] = std::array::from_fn(|i| rng.random_range(lower[i]..=upper[i]));
        if let Extend::Advanced(new) | Extend::Reached(new) = a.extend(&sample, p, &mut is_free) {
            let target = a.q[new];
            loop {
                match b.extend(&target, p, &mut is_free) {
                    Extend::Advanced(_) => continue,
                    Extend::Trapped => break,
                    Extend::Reached(meet) => {
                        let mut from_a = a.path_to_root(new);
                        from_a.reverse();
                        let from_b = b.path_to_root(meet);
                        from_a.extend(from_b.into_iter().skip(1));
                        if !a_is_start {
                            from_a.reverse();
                        }
                        return Ok(shortcut(from_a, p, rng, &mut is_free));
                    }
                }
            }
        }
        std::mem::swap(&mut a, &mut b);
        a_is_start = !a_is_start;
    }
    Err(RrtError::NotFound { samples: p.max_samples })
}

/// Random shortcuts: replaces the stretch between two waypoints by a straight segment when free.
pub fn shortcut<const N: usize, R: Rng>(
    mut path: Vec<[f64; N]>,
    p: &RrtParams,
    rng: &mut R,
    is_free: &mut impl FnMut(&[f64; N]) -> bool,
) -> Vec<[f64; N]> {
    for _ in 0..p.shortcut_tries {
        if path.len() < 3 {
            break;
        }
        let i = rng.random_range(0..path.len() - 2);
        let j = rng.random_range(i + 2..path.len());
        if edge_free(&path[i], &path[j], p.resolution, is_free) {
            path.drain(i + 1..j);
        }
    }
    path
}
