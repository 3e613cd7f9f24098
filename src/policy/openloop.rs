//! The open-loop report: the policy fed each step of held-out demonstrations as recorded,
//! its first predicted action compared with the recorded one — position error in cm, rotation
//! error in degrees, gripper agreement — per segment of the demonstration, and how far off in
//! time its gripper closes and opens, and how well the chunks predicted before the first grasp
//! foresee where it closes. Closed-loop failures that this report does not show are drift, not
//! fitting.

use std::fmt::Write as _;

use serde::Serialize;
use tch::Tensor;

use super::checkpoint::{Observation, Policy};
use super::config::releases_before;
use super::dataset::{Dataset, Demo};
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
    /// Where the first grasp is foreseen from steps before it, per lead time.
    pub grasp_foresight: Vec<GraspForesight>,
    /// Per camera (in the policy's order): its name, the mean over the episodes' first frames of
    /// how many cells its keypoints' softmaxes spread over, and the map's cells.
    pub keypoint_spread: Vec<(String, f64, i64)>,
    /// With a scene attention, per task (its first held-out episode): each slot's most attended
    /// object (`nothing` for the null key) and its weight.
    pub scene_attention: Vec<(String, Vec<(String, f64)>)>,
}

/// How well the chunk predicted `lead_steps` before a demonstration's first close command
/// foresees where the gripper closes: its row for the close step against the recorded target
/// there, in the table plane. A policy that locates the object has a slope near 1; one that
/// closes where the object usually is, near 0.
#[derive(Clone, Debug, Serialize)]
pub struct GraspForesight {
    /// Control steps before the close it was predicted at.
    pub lead_steps: usize,
    /// Episodes with a close at least that late.
    pub episodes: usize,
    /// Mean distance in the table plane of the predicted from the recorded close position, cm.
    pub xy_error_cm: f64,
    /// The same for the task's mean recorded close position (what predicting the mean scores), cm.
    pub mean_xy_error_cm: f64,
    /// Least-squares slope of the predicted on the recorded close position, both about their
    /// task's mean recorded one, x and y pooled.
    pub slope: f64,
}

/// Lead times of the grasp foresight, control steps (within a 16-step chunk).
const FORESIGHT_LEADS: [usize; 3] = [4, 8, 15];

/// Per episode: its task, the recorded close position (x, y) and, per [`foreseers`] row, the
/// predicted one.
type CloseSample = (usize, [f64; 2], Vec<Option<[f64; 2]>>);

fn foresight(samples: &[CloseSample]) -> Vec<GraspForesight> {
    let mut mean_of: std::collections::BTreeMap<usize, ([f64; 2], usize)> = Default::default();
    for (task, rec, _) in samples {
        let e = mean_of.entry(*task).or_insert(([0.0; 2], 0));
        e.0 = [e.0[0] + rec[0], e.0[1] + rec[1]];
        e.1 += 1;
    }
    let mean = |task: usize| mean_of.get(&task).map_or([0.0; 2], |(s, n)| [s[0] / *n as f64, s[1] / *n as f64]);
    FORESIGHT_LEADS
        .iter()
        .enumerate()
        .filter_map(|(k, &lead)| {
            let (mut n, mut err, mut base, mut sxy, mut sxx) = (0usize, 0.0, 0.0, 0.0, 0.0);
            for (task, rec, preds) in samples {
                let Some(Some(p)) = preds.get(k) else { continue };
                let m = mean(*task);
                n += 1;
                err += (p[0] - rec[0]).hypot(p[1] - rec[1]);
                base += (m[0] - rec[0]).hypot(m[1] - rec[1]);
                for a in 0..2 {
                    sxy += (p[a] - m[a]) * (rec[a] - m[a]);
                    sxx += (rec[a] - m[a]).powi(2);
                }
            }
            (n > 0).then(|| GraspForesight {
                lead_steps: lead,
                episodes: n,
                xy_error_cm: 100.0 * err / n as f64,
                mean_xy_error_cm: 100.0 * base / n as f64,
                slope: if sxx > 0.0 { sxy / sxx } else { f64::NAN },
            })
        })
        .collect()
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

/// What a policy would have seen at one step of a recorded demonstration.
struct DemoStep {
    images: Tensor,
    history: Vec<[f32; 10]>,
    releases: usize,
}

impl DemoStep {
    /// Step `t` of `demo` with a history of `h` poses.
    fn of(demo: &Demo, t: usize, h: usize) -> DemoStep {
        DemoStep {
            images: demo.frame(t),
            history: (0..h).rev().map(|k| demo.tcp[t.saturating_sub(k)]).collect(),
            releases: releases_before(&demo.actions, t),
        }
    }

    /// As the policy takes it, with `demo`'s sensed scene.
    fn observation<'a>(&'a self, demo: &'a Demo) -> Observation<'a> {
        Observation { images: &self.images, history: &self.history, scene: &demo.scene, releases: self.releases }
    }
}

/// Runs the policy open-loop over `data`'s validation episodes (an error when the policy
/// cannot encode one of their tasks).
pub fn open_loop(policy: &Policy, data: &Dataset) -> Result<OpenLoopReport, super::PolicyError> {
    let names = if policy.net.config.scene_slots > 0 { data.scene_names() } else { Vec::new() };
    let bare = data.task_texts(&policy.net.config);
    let tasks: Vec<&str> = data.tasks.iter().chain(&names).chain(&bare).map(String::as_str).collect();
    policy.prepare_tasks(&tasks, None)?;
    let mut per: Vec<Acc> = Segment::ALL.iter().map(|_| Acc::default()).collect();
    let mut all = Acc::default();
    let (mut close_dt, mut open_dt) = (Vec::new(), Vec::new());
    let mut closes: Vec<CloseSample> = Vec::new();
    let chunk = policy.net.config.chunk as usize;
    let dt = 1.0 / policy.net.config.control_hz;
    let cameras = &policy.net.config.cameras;
    let mut spread: Vec<(String, f64, i64)> = cameras.iter().map(|c| (c.clone(), 0.0, 0)).collect();
    let mut attention: Vec<(String, Vec<(String, f64)>)> = Vec::new();
    for &i in &data.val {
        let demo = &data.demos[i];
        let task = &data.tasks[demo.task];
        if !attention.iter().any(|(t, _)| t == task)
            && let Some(weights) = policy.scene_attention(task, &demo.scene)
        {
            let top = weights
                .iter()
                .map(|w| {
                    let (k, v) =
                        w.iter().enumerate().fold((0, f64::MIN), |b, (k, v)| if *v > b.1 { (k, *v) } else { b });
                    let name = if k == 0 { "nothing".to_string() } else { demo.scene[k - 1].name.clone() };
                    (name, v)
                })
                .collect();
            attention.push((task.clone(), top));
        }
        for (acc, (cells, map)) in spread.iter_mut().zip(policy.keypoint_spread(&demo.frame(0), task)) {
            acc.1 += cells / data.val.len() as f64;
            acc.2 = map;
        }
        let h = policy.net.config.history as usize;
        let preds: Vec<[f64; 10]> = (0..demo.tcp.len())
            .map(|t| {
                let step = DemoStep::of(demo, t, h);
                policy.act(task, &step.observation(demo)).first().copied().unwrap_or([f64::NAN; 10])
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
            let predicted: Vec<Option<[f64; 2]>> = FORESIGHT_LEADS
                .iter()
                .map(|&lead| {
                    (lead <= c && lead < chunk).then(|| {
                        let step = DemoStep::of(demo, c - lead, h);
                        let at = policy.act(task, &step.observation(demo));
                        at.get(lead).map_or([f64::NAN; 2], |a| [a[0], a[1]])
                    })
                })
                .collect();
            let rec = demo.actions[c];
            closes.push((demo.task, [f64::from(rec[0]), f64::from(rec[1])], predicted));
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
        grasp_foresight: foresight(&closes),
        keypoint_spread: if data.val.is_empty() { Vec::new() } else { spread },
        scene_attention: attention,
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
        if !self.keypoint_spread.is_empty() {
            let cams: Vec<String> =
                self.keypoint_spread.iter().map(|(name, cells, map)| format!("{name} {cells:.1} of {map}")).collect();
            let _ = writeln!(
                s,
                "\nKeypoint spread at the first step (cells each softmax covers, of the map's; near the whole map, a keypoint averages the frame instead of marking one thing): {}",
                cams.join(", ")
            );
        }
        if !self.scene_attention.is_empty() {
            s.push_str("\nScene attention at a held-out episode's first step (each slot's most attended object and its weight):\n\n");
            s.push_str("| task | slots |\n|---|---|\n");
            for (task, slots) in &self.scene_attention {
                let cells: Vec<String> = slots.iter().map(|(name, w)| format!("{name} {w:.2}")).collect();
                let _ = writeln!(s, "| {task} | {} |", cells.join(", "));
            }
        }
        if !self.grasp_foresight.is_empty() {
            s.push_str("\nThe first grasp foreseen (the chunk's row for the close step, in the table plane; slope 1: it follows the object, 0: it closes where the object usually is):\n\n");
            s.push_str("| before the close | episodes | error (cm) | the task's mean position (cm) | slope |\n");
            s.push_str("|---|---:|---:|---:|---:|\n");
            for f in &self.grasp_foresight {
                let when = format!("{} steps", f.lead_steps);
                let _ = writeln!(
                    s,
                    "| {when} | {} | {:.2} | {:.2} | {:.2} |",
                    f.episodes, f.xy_error_cm, f.mean_xy_error_cm, f.slope
                );
            }
        }
        s
    }
}
