//! The open-loop report: the policy fed each step of held-out demonstrations as recorded,
//! its first predicted action compared with the recorded one — position error in cm, rotation
//! error in degrees, gripper agreement — per segment of the demonstration, and how far off in
//! time its gripper closes and opens. Closed-loop failures that this report does not show are
//! drift, not fitting.

use std::fmt::Write as _;

use serde::Serialize;

use super::checkpoint::Policy;
use super::dataset::Dataset;
use crate::data::pose_from_action;

/// Steps either side of a gripper command change that count as its grasp or release segment.
const TRANSITION_STEPS: usize = 3;

/// The phase of a demonstration a step belongs to, from the recorded gripper command.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Segment {
    /// Before the first change of the gripper command, or open on the way to the next grasp.
    Approach,
    /// Within three steps of a close command.
    Grasp,
    /// The gripper closed, away from its transitions.
    Carry,
    /// Within three steps of an open command.
    Release,
    /// After a last change to open.
    Retreat,
}

impl Segment {
    /// Every segment, in order.
    pub const ALL: [Segment; 5] =
        [Segment::Approach, Segment::Grasp, Segment::Carry, Segment::Release, Segment::Retreat];

    /// Its name in tables.
    pub fn name(self) -> &'static str {
        match self {
            Segment::Approach => "approach",
            Segment::Grasp => "grasp",
            Segment::Carry => "carry",
            Segment::Release => "release",
            Segment::Retreat => "retreat",
        }
    }
}

/// The errors of one segment.
#[derive(Clone, Debug, Default, Serialize)]
pub struct SegmentErrors {
    /// Steps in it.
    pub steps: usize,
    /// Mean position error, cm.
    pub position_cm: f64,
    /// 90th percentile of the position error, cm.
    pub position_p90_cm: f64,
    /// Mean rotation error, degrees.
    pub rotation_deg: f64,
    /// Fraction of steps whose gripper command (probability over 0.5) matches the recorded one.
    pub gripper_agreement: f64,
}

/// The open-loop report over a dataset's validation episodes.
#[derive(Clone, Debug, Default, Serialize)]
pub struct OpenLoopReport {
    /// Episodes evaluated.
    pub episodes: usize,
    /// Per segment, in [`Segment::ALL`] order (segments with no step are left out).
    pub segments: Vec<(Segment, SegmentErrors)>,
    /// All steps together.
    pub overall: SegmentErrors,
    /// Mean |predicted − recorded| time of the first change to a close command, seconds, over
    /// the episodes that have one (`None`: none has; a push that starts closed has none).
    pub close_timing_s: Option<f64>,
    /// The same for the first open command after it.
    pub open_timing_s: Option<f64>,
}

/// The segment of every step of a recorded gripper command sequence (`true` closed): within
/// three steps of a change to closed, grasp; of a change to open, release; before the first
/// change, approach; after a last change to open, retreat; otherwise carry while closed and
/// approach (to the next grasp) while open.
pub fn segments(grip: &[bool]) -> Vec<Segment> {
    let changes: Vec<(usize, bool)> =
        (1..grip.len()).filter(|&t| grip[t] != grip[t - 1]).map(|t| (t, grip[t])).collect();
    let first = changes.first().map_or(usize::MAX, |c| c.0);
    let retreat_from = changes.last().filter(|c| !c.1).map_or(usize::MAX, |c| c.0);
    (0..grip.len())
        .map(|t| {
            let near = changes.iter().find(|(c, _)| t + TRANSITION_STEPS >= *c && t <= c + TRANSITION_STEPS);
            match near {
                Some((_, true)) => Segment::Grasp,
                Some((_, false)) => Segment::Release,
                None if t < first => Segment::Approach,
                None if t >= retreat_from => Segment::Retreat,
                None if grip[t] => Segment::Carry,
                None => Segment::Approach,
            }
        })
        .collect()
}

/// The first step after the start at which the command changes to `closed`.
fn first_change(grip: &[bool], from: usize, closed: bool) -> Option<usize> {
    (from.max(1)..grip.len()).find(|&t| grip[t] == closed && grip[t - 1] != closed)
}

/// One step's errors: position (m), rotation (rad), gripper agreement.
fn step_error(pred: &[f64; 10], rec: &[f32; 10]) -> (f64, f64, bool) {
    let rec: [f64; 10] = rec.map(f64::from);
    let (p, gp) = pose_from_action(pred);
    let (r, gr) = pose_from_action(&rec);
    let dpos = (p.translation.vector - r.translation.vector).norm();
    let drot = p.rotation.angle_to(&r.rotation);
    (dpos, drot, (gp > 0.5) == (gr > 0.5))
}

#[derive(Default)]
struct Acc {
    pos: Vec<f64>,
    rot: f64,
    agree: usize,
}

impl Acc {
    fn push(&mut self, (dp, dr, ok): (f64, f64, bool)) {
        self.pos.push(dp);
        self.rot += dr;
        self.agree += ok as usize;
    }

    fn finish(mut self) -> SegmentErrors {
        let n = self.pos.len();
        if n == 0 {
            return SegmentErrors::default();
        }
        self.pos.sort_by(f64::total_cmp);
        let p90 = self.pos[((n as f64 * 0.9).ceil() as usize).clamp(1, n) - 1];
        SegmentErrors {
            steps: n,
            position_cm: 100.0 * self.pos.iter().sum::<f64>() / n as f64,
            position_p90_cm: 100.0 * p90,
            rotation_deg: (self.rot / n as f64).to_degrees(),
            gripper_agreement: self.agree as f64 / n as f64,
        }
    }
}

/// Runs the policy open-loop over `data`'s validation episodes (an error when the policy
/// cannot encode one of their tasks).
pub fn open_loop(policy: &Policy, data: &Dataset) -> Result<OpenLoopReport, super::PolicyError> {
    let tasks: Vec<&str> = data.tasks.iter().map(String::as_str).collect();
    policy.prepare_tasks(&tasks, None)?;
    let mut per: Vec<Acc> = Segment::ALL.iter().map(|_| Acc::default()).collect();
    let mut all = Acc::default();
    let (mut close_dt, mut open_dt) = (Vec::new(), Vec::new());
    let dt = 1.0 / policy.net.config.control_hz;
    for &i in &data.val {
        let demo = &data.demos[i];
        let task = &data.tasks[demo.task];
        let h = policy.net.config.history as usize;
        let preds: Vec<[f64; 10]> = (0..demo.tcp.len())
            .map(|t| {
                let history: Vec<[f32; 10]> = (0..h).rev().map(|k| demo.tcp[t.saturating_sub(k)]).collect();
                policy.act(&demo.frame(t), &history, task).first().copied().unwrap_or([f64::NAN; 10])
            })
            .collect();
        let rec_grip: Vec<bool> = demo.actions.iter().map(|a| a[9] > 0.5).collect();
        let pred_grip: Vec<bool> = preds.iter().map(|a| a[9] > 0.5).collect();
        for ((seg, p), r) in segments(&rec_grip).into_iter().zip(&preds).zip(&demo.actions) {
            let e = step_error(p, r);
            per[Segment::ALL.iter().position(|s| *s == seg).unwrap_or(0)].push(e);
            all.push(e);
        }
        if let Some(c) = first_change(&rec_grip, 0, true) {
            let pc = first_change(&pred_grip, 0, true).unwrap_or(rec_grip.len());
            close_dt.push((pc as f64 - c as f64).abs() * dt);
            if let Some(o) = first_change(&rec_grip, c, false) {
                let po = first_change(&pred_grip, pc, false).unwrap_or(rec_grip.len());
                open_dt.push((po as f64 - o as f64).abs() * dt);
            }
        }
    }
    let mean = |v: &[f64]| (!v.is_empty()).then(|| v.iter().sum::<f64>() / v.len() as f64);
    Ok(OpenLoopReport {
        episodes: data.val.len(),
        segments: Segment::ALL.into_iter().zip(per.into_iter().map(Acc::finish)).filter(|(_, e)| e.steps > 0).collect(),
        overall: all.finish(),
        close_timing_s: mean(&close_dt),
        open_timing_s: mean(&open_dt),
    })
}

impl OpenLoopReport {
    /// The report as a Markdown table.
    pub fn to_markdown(&self) -> String {
        let mut s = format!("Open loop on {} held-out demonstrations:\n\n", self.episodes);
        s.push_str("| segment | steps | position error (cm) | p90 (cm) | rotation error (°) | gripper agrees |\n");
        s.push_str("|---|---:|---:|---:|---:|---:|\n");
        let row = |s: &mut String, name: &str, e: &SegmentErrors| {
            let _ = writeln!(
                s,
                "| {name} | {} | {:.2} | {:.2} | {:.2} | {:.1} % |",
                e.steps,
                e.position_cm,
                e.position_p90_cm,
                e.rotation_deg,
                100.0 * e.gripper_agreement
            );
        };
        for (seg, e) in &self.segments {
            row(&mut s, seg.name(), e);
        }
        row(&mut s, "**all**", &self.overall);
        let t = |v: Option<f64>| v.map_or("no grasp".to_string(), |v| format!("{v:.2} s"));
        let _ = writeln!(
            s,
            "\nGripper timing error (first close, first open after it): {}, {}",
            t(self.close_timing_s),
            t(self.open_timing_s)
        );
        s
    }
}
