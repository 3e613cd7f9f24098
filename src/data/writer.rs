//! The episode writer: create → write steps → finish (rename into place). Dropped unfinished,
//! it removes its partial file.

use std::collections::BTreeMap;
use std::fs::File;
use std::io::BufWriter;
use std::path::{Path, PathBuf};

use foxglove::Encode;
use foxglove::schemas::{
    CameraCalibration, FrameTransform, JointState, JointStates, Log, Quaternion, RawImage, Timestamp, Vector3, log,
};

use super::episode::{EpisodeMeta, Step};
use super::error::DataError;
use crate::math::Pose;
use crate::sense::Camera;

/// JSON schema of the one `/bbsea/episode` message: what the episode was asked and answered.
const EPISODE_SCHEMA: &str = r#"{"title":"bbsea.Episode","type":"object","properties":{"task":{"type":"string"},"seed":{"type":"integer"},"attempt":{"type":"integer"},"brain":{"type":"string"},"plan":{"type":"array","items":{"type":"string"}},"verdict":{"type":"string"},"reasoning":{"type":"string"},"truth_success":{"type":["boolean","null"]},"graphs":{"type":"array","items":{"type":"string"}}},"required":["task","plan","verdict"]}"#;

/// The jsonschema of the `/bbsea/step` messages.
const STEP_SCHEMA: &str = r#"{"title":"bbsea.Step","type":"object","properties":{"t":{"type":"number","description":"sim time, s"},"q":{"type":"array","items":{"type":"number"},"minItems":6,"maxItems":6,"description":"arm joint angles, rad"},"tcp":{"type":"array","items":{"type":"number"},"minItems":10,"maxItems":10,"description":"measured tool pose: position, top two rotation rows, finger gap"},"gripper_width_m":{"type":"number"},"action":{"type":"array","items":{"type":"number"},"minItems":10,"maxItems":10,"description":"end-effector target: position, top two rotation rows, gripper (1 close, 0 open)"}},"required":["t","q","tcp","gripper_width_m","action"]}"#;

/// Where a file is written before it is finished.
pub fn partial_path(path: &Path) -> PathBuf {
    let mut s = path.as_os_str().to_owned();
    s.push(".partial");
    PathBuf::from(s)
}

struct CameraChannels {
    name: String,
    rgb: u16,
    depth: u16,
}

/// Writes one episode to an MCAP file.
pub struct EpisodeWriter {
    path: PathBuf,
    partial: PathBuf,
    mcap: Option<mcap::Writer<BufWriter<File>>>,
    cameras: Vec<CameraChannels>,
    tf: u16,
    joints: u16,
    step: u16,
    sequence: u32,
    joint_names: Vec<String>,
}

fn ts(t: f64) -> (u64, Timestamp) {
    let ns = (t.max(0.0) * 1e9).round() as u64;
    (ns, Timestamp::new((ns / 1_000_000_000) as u32, (ns % 1_000_000_000) as u32))
}

fn transform(t: f64, parent: &str, child: &str, p: &Pose) -> FrameTransform {
    let q = p.rotation.into_inner();
    let v = p.translation.vector;
    FrameTransform {
        timestamp: Some(ts(t).1),
        parent_frame_id: parent.into(),
        child_frame_id: child.into(),
        translation: Some(Vector3 { x: v.x, y: v.y, z: v.z }),
        rotation: Some(Quaternion { x: q.i, y: q.j, z: q.k, w: q.w }),
    }
}

impl EpisodeWriter {
    /// Opens `<path>.partial` and writes the schemas, channels and the cameras' calibrations.
    /// `joint_names` name the arm joints of each step's `q`, in order.
    pub fn create(path: &Path, cameras: &[Camera], joint_names: &[&str]) -> Result<EpisodeWriter, DataError> {
        let partial = partial_path(path);
        if let Some(dir) = path.parent().filter(|d| !d.as_os_str().is_empty()) {
            std::fs::create_dir_all(dir).map_err(|e| DataError::Io { path: dir.to_path_buf(), source: e })?;
        }
        let file = File::create(&partial).map_err(|e| DataError::Io { path: partial.clone(), source: e })?;
        let mcap_err = |e: mcap::McapError| DataError::Mcap { path: partial.clone(), message: e.to_string() };
        let mut w = mcap::WriteOptions::new()
            .compression(Some(mcap::Compression::Zstd))
            .profile("")
            .library(format!("bbsea {}", env!("CARGO_PKG_VERSION")))
            .chunk_size(Some(1 << 20))
            .create(BufWriter::new(file))
            .map_err(mcap_err)?;
        let schema =
            |w: &mut mcap::Writer<BufWriter<File>>, s: Option<foxglove::Schema>| -> Result<u16, mcap::McapError> {
                let s = s.ok_or(mcap::McapError::UnexpectedEof)?;
                w.add_schema(&s.name, &s.encoding, &s.data)
            };
        let image_schema = schema(&mut w, RawImage::get_schema()).map_err(mcap_err)?;
        let calib_schema = schema(&mut w, CameraCalibration::get_schema()).map_err(mcap_err)?;
        let tf_schema = schema(&mut w, FrameTransform::get_schema()).map_err(mcap_err)?;
        let joints_schema = schema(&mut w, JointStates::get_schema()).map_err(mcap_err)?;
        let step_schema = w.add_schema("bbsea.Step", "jsonschema", STEP_SCHEMA.as_bytes()).map_err(mcap_err)?;
        let none = BTreeMap::new();
        let tf = w.add_channel(tf_schema, "/tf", "protobuf", &none).map_err(mcap_err)?;
        let joints = w.add_channel(joints_schema, "/joint_states", "protobuf", &none).map_err(mcap_err)?;
        let step = w.add_channel(step_schema, "/bbsea/step", "json", &none).map_err(mcap_err)?;
        let mut out = EpisodeWriter {
            path: path.to_path_buf(),
            partial: partial.clone(),
            mcap: None,
            cameras: Vec::new(),
            tf,
            joints,
            step,
            sequence: 0,
            joint_names: joint_names.iter().map(|n| n.to_string()).collect(),
        };
        let mut calibrations = Vec::new();
        for c in cameras {
            let rgb =
                w.add_channel(image_schema, &format!("/camera/{}/rgb", c.name), "protobuf", &none).map_err(mcap_err)?;
            let depth = w
                .add_channel(image_schema, &format!("/camera/{}/depth", c.name), "protobuf", &none)
                .map_err(mcap_err)?;
            let calib = w
                .add_channel(calib_schema, &format!("/camera/{}/calibration", c.name), "protobuf", &none)
                .map_err(mcap_err)?;
            out.cameras.push(CameraChannels { name: c.name.clone(), rgb, depth });
            calibrations.push((calib, c.clone()));
        }
        out.mcap = Some(w);
        for (calib, c) in calibrations {
            let f = c.focal_px();
            let (cx, cy) = (0.5 * c.width as f64, 0.5 * c.height as f64);
            let msg = CameraCalibration {
                timestamp: Some(ts(0.0).1),
                frame_id: format!("camera_{}", c.name),
                width: c.width as u32,
                height: c.height as u32,
                distortion_model: "plumb_bob".into(),
                d: vec![0.0; 5],
                k: vec![f, 0.0, cx, 0.0, f, cy, 0.0, 0.0, 1.0],
                r: vec![1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0],
                p: vec![f, 0.0, cx, 0.0, 0.0, f, cy, 0.0, 0.0, 0.0, 1.0, 0.0],
            };
            out.put(calib, 0.0, &msg)?;
            let parent = if c.on_tool { "tcp" } else { "world" };
            out.put(tf, 0.0, &transform(0.0, parent, &format!("camera_{}", c.name), &c.world_from_camera))?;
        }
        Ok(out)
    }

    fn put<M: Encode>(&mut self, channel: u16, t: f64, msg: &M) -> Result<(), DataError> {
        let mut buf = Vec::with_capacity(msg.encoded_len().unwrap_or(256));
        msg.encode(&mut buf).map_err(|e| DataError::Mcap { path: self.partial.clone(), message: e.to_string() })?;
        self.put_bytes(channel, t, &buf)
    }

    fn put_bytes(&mut self, channel: u16, t: f64, data: &[u8]) -> Result<(), DataError> {
        let (ns, _) = ts(t);
        let header = mcap::records::MessageHeader {
            channel_id: channel,
            sequence: self.sequence,
            log_time: ns,
            publish_time: ns,
        };
        self.sequence += 1;
        let partial = self.partial.clone();
        let w = self
            .mcap
            .as_mut()
            .ok_or_else(|| DataError::Mcap { path: partial.clone(), message: "writer already finished".into() })?;
        w.write_to_known_channel(&header, data).map_err(|e| DataError::Mcap { path: partial, message: e.to_string() })
    }

    /// Appends one step: its images, the tool's transform and the step message.
    pub fn write_step(&mut self, step: &Step) -> Result<(), DataError> {
        let t = step.t;
        for img in &step.images {
            let Some(ch) = self.cameras.iter().find(|c| c.name == img.camera) else {
                return Err(DataError::NotAnEpisode {
                    path: self.partial.clone(),
                    reason: format!("camera '{}' was not declared", img.camera),
                });
            };
            let (rgb_ch, depth_ch) = (ch.rgb, ch.depth);
            let frame_id = format!("camera_{}", img.camera);
            let rgb = RawImage {
                timestamp: Some(ts(t).1),
                frame_id: frame_id.clone(),
                width: img.width,
                height: img.height,
                encoding: "rgb8".into(),
                step: 3 * img.width,
                data: img.rgb.clone().into(),
            };
            self.put(rgb_ch, t, &rgb)?;
            let mut bytes = Vec::with_capacity(4 * img.depth.len());
            for d in &img.depth {
                bytes.extend_from_slice(&d.to_le_bytes());
            }
            let depth = RawImage {
                timestamp: Some(ts(t).1),
                frame_id,
                width: img.width,
                height: img.height,
                encoding: "32FC1".into(),
                step: 4 * img.width,
                data: bytes.into(),
            };
            self.put(depth_ch, t, &depth)?;
        }
        let (pose, _) = super::episode::pose_from_action(&step.tcp);
        self.put(self.tf, t, &transform(t, "world", "tcp", &pose))?;
        let mut joints: Vec<JointState> = self
            .joint_names
            .iter()
            .zip(step.q)
            .map(|(name, q)| JointState {
                name: name.to_string(),
                position: Some(q),
                velocity: None,
                acceleration: None,
                effort: None,
            })
            .collect();
        joints.push(JointState {
            name: "finger_gap".into(),
            position: Some(step.gripper_width_m),
            velocity: None,
            acceleration: None,
            effort: None,
        });
        self.put(self.joints, t, &JointStates { timestamp: Some(ts(t).1), joints })?;
        let json = serde_json::to_vec(step)
            .map_err(|e| DataError::Mcap { path: self.partial.clone(), message: e.to_string() })?;
        self.put_bytes(self.step, t, &json)
    }

    /// Writes the metadata, closes the file, syncs it and renames it to its final name.
    pub fn finish(mut self, meta: &EpisodeMeta) -> Result<PathBuf, DataError> {
        let partial = self.partial.clone();
        let mcap_err = |e: mcap::McapError| DataError::Mcap { path: partial.clone(), message: e.to_string() };
        let json = serde_json::to_string(meta)
            .map_err(|e| DataError::Mcap { path: partial.clone(), message: e.to_string() })?;
        let mut w = self
            .mcap
            .take()
            .ok_or_else(|| DataError::Mcap { path: partial.clone(), message: "writer already finished".into() })?;
        // The plan and the verdict also as one message at t = 0, for a Raw Messages panel (a
        // viewer shows metadata nowhere on its timeline).
        let mut summary = serde_json::json!({
            "task": meta.task,
            "seed": meta.seed,
            "attempt": meta.attempt,
            "brain": meta.brain,
            "plan": meta.plan,
            "verdict": meta.verdict,
            "reasoning": meta.reasoning,
            "truth_success": meta.truth_success,
            "graphs": meta.graphs,
        });
        if !meta.perturbations.is_empty() {
            summary["perturbations"] = serde_json::to_value(&meta.perturbations).unwrap_or_default();
        }
        let schema = w.add_schema("bbsea.Episode", "jsonschema", EPISODE_SCHEMA.as_bytes()).map_err(mcap_err)?;
        let channel = w.add_channel(schema, "/bbsea/episode", "json", &BTreeMap::new()).map_err(mcap_err)?;
        let header =
            mcap::records::MessageHeader { channel_id: channel, sequence: self.sequence, log_time: 0, publish_time: 0 };
        w.write_to_known_channel(&header, summary.to_string().as_bytes()).map_err(mcap_err)?;
        if !meta.perturbations.is_empty() {
            // Each perturbation as a log line at its instant: a Log panel and the timeline show it.
            let s = Log::get_schema().ok_or(mcap::McapError::UnexpectedEof).map_err(mcap_err)?;
            let schema = w.add_schema(&s.name, &s.encoding, &s.data).map_err(mcap_err)?;
            let channel = w.add_channel(schema, "/bbsea/events", "protobuf", &BTreeMap::new()).map_err(mcap_err)?;
            for (k, e) in meta.perturbations.iter().enumerate() {
                let msg = Log {
                    timestamp: Some(ts(e.t_s).1),
                    level: log::Level::Warning as i32,
                    message: e.describe(),
                    name: "bbsea.perturbation".into(),
                    file: String::new(),
                    line: 0,
                };
                let mut buf = Vec::with_capacity(msg.encoded_len().unwrap_or(128));
                msg.encode(&mut buf).map_err(|e| DataError::Mcap { path: partial.clone(), message: e.to_string() })?;
                let (ns, _) = ts(e.t_s);
                let header = mcap::records::MessageHeader {
                    channel_id: channel,
                    sequence: self.sequence + 1 + k as u32,
                    log_time: ns,
                    publish_time: ns,
                };
                w.write_to_known_channel(&header, &buf).map_err(mcap_err)?;
            }
        }
        let mut fields = BTreeMap::new();
        fields.insert("schema_version".to_string(), meta.schema_version.to_string());
        fields.insert("task".to_string(), meta.task.clone());
        fields.insert("seed".to_string(), meta.seed.to_string());
        fields.insert("json".to_string(), json);
        w.write_metadata(&mcap::records::Metadata { name: "bbsea.episode".into(), metadata: fields })
            .map_err(mcap_err)?;
        w.finish().map_err(mcap_err)?;
        let file =
            w.into_inner().into_inner().map_err(|e| DataError::Io { path: partial.clone(), source: e.into_error() })?;
        file.sync_all().map_err(|e| DataError::Io { path: partial.clone(), source: e })?;
        drop(file);
        std::fs::rename(&partial, &self.path).map_err(|e| DataError::Io { path: self.path.clone(), source: e })?;
        Ok(self.path.clone())
    }
}

impl Drop for EpisodeWriter {
    fn drop(&mut self) {
        if self.mcap.take().is_some() {
            let _ = std::fs::remove_file(&self.partial);
        }
    }
}
