//! Time parameterisation of a joint path: each segment follows a synchronised trapezoidal
//! profile under per-joint velocity and acceleration limits, sampled at a fixed rate.

/// Joint velocity and acceleration limits.
#[derive(Clone, Copy, Debug)]
pub struct Limits {
    /// rad/s.
    pub velocity: f64,
    /// rad/s².
    pub acceleration: f64,
}

impl Default for Limits {
    fn default() -> Self {
        Limits { velocity: 1.2, acceleration: 4.0 }
    }
}

/// Position and velocity samples every `dt` seconds along the path (the last one at rest).
pub fn time_parameterize(path: &[[f64; 6]], lim: &Limits, dt: f64) -> Vec<([f64; 6], [f64; 6])> {
    let mut out = Vec::new();
    for w in path.windows(2) {
        let (a, b) = (w[0], w[1]);
        let d = (0..6).map(|i| (b[i] - a[i]).abs()).fold(0.0, f64::max);
        if d < 1e-9 {
            continue;
        }
        let (v, acc) = (lim.velocity, lim.acceleration);
        // Time to cover d with a trapezoid (or a triangle when it never reaches v).
        let (t_total, t_acc, v_peak) = if d > v * v / acc {
            (d / v + v / acc, v / acc, v)
        } else {
            let t = (d / acc).sqrt();
            (2.0 * t, t, acc * t)
        };
        let steps = (t_total / dt).ceil() as usize;
        for k in 1..=steps {
            let t = (k as f64 * dt).min(t_total);
            let (s, sd) = if t < t_acc {
                (0.5 * acc * t * t, acc * t)
            } else if t > t_total - t_acc {
                let r = t_total - t;
                (d - 0.5 * acc * r * r, acc * r)
            } else {
                (0.5 * acc * t_acc * t_acc + v_peak * (t - t_acc), v_peak)
            };
            let f = s / d;
            let q: [f64; 6] = std::array::from_fn(|i| a[i] + f * (b[i] - a[i]));
            let qd: [f64; 6] = std::array::from_fn(|i| sd / d * (b[i] - a[i]));
            out.push((q, qd));
        }
    }
    if let (Some(last), Some(end)) = (out.last_mut(), path.last()) {
        *last = (*end, [0.0; 6]);
    }
    out
}
