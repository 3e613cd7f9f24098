//! Reading episodes back: the whole episode for training, or a cheap summary from the file's
//! summary section for `inspect`.

use std::path::{Path, PathBuf};

use prost::Message as _;
use serde::Serialize;

use super::Episode;
use super::episode::{CameraImage, EpisodeMeta, SCHEMA_VERSION, Step};
use super::error::DataError;

/// What `inspect` shows of one file, read from its summary and metadata only.
#[derive(Clone, Debug, Serialize)]
pub struct EpisodeSummary {
    /// The file.
    pub path: PathBuf,
    /// Its size, bytes.
    pub bytes: u64,
    /// The episode's metadata.
    pub meta: EpisodeMeta,
    /// Recorded steps.
    pub steps: u64,
    /// Messages of all channels.
    pub messages: u64,
    /// Sim time covered, seconds.
    pub duration_s: f64,
}

fn read_bytes(path: &Path) -> Result<Vec<u8>, DataError> {
    std::fs::read(path).map_err(|e| DataError::Io { path: path.to_path_buf(), source: e })
}

fn mcap_error(path: &Path, e: mcap::McapError) -> DataError {
    match e {
        mcap::McapError::BadFooter | mcap::McapError::UnexpectedEof | mcap::McapError::UnexpectedEoc => {
            DataError::Truncated { path: path.to_path_buf() }
        }
        e => DataError::Mcap { path: path.to_path_buf(), message: e.to_string() },
    }
}

fn not_episode(path: &Path, reason: impl Into<String>) -> DataError {
    DataError::NotAnEpisode { path: path.to_path_buf(), reason: reason.into() }
}

fn read_meta(path: &Path, buf: &[u8]) -> Result<(EpisodeMeta, mcap::Summary), DataError> {
    if buf.len() < 8 || &buf[buf.len() - 8..] != mcap::MAGIC {
        return Err(DataError::Truncated { path: path.to_path_buf() });
    }
    let summary = mcap::Summary::read(buf)
        .map_err(|e| mcap_error(path, e))?
        .ok_or_else(|| not_episode(path, "no summary section"))?;
    let index = summary
        .metadata_indexes
        .iter()
        .find(|m| m.name == "bbsea.episode")
        .ok_or_else(|| not_episode(path, "no 'bbsea.episode' metadata"))?;
    let record = mcap::read::metadata(buf, index).map_err(|e| mcap_error(path, e))?;
    let version: u32 = record
        .metadata
        .get("schema_version")
        .and_then(|v| v.parse().ok())
        .ok_or_else(|| not_episode(path, "no schema_version"))?;
    if version != SCHEMA_VERSION {
        return Err(not_episode(path, format!("schema version {version}, this build reads {SCHEMA_VERSION}")));
    }
    let json = record.metadata.get("json").ok_or_else(|| not_episode(path, "no episode json"))?;
    let meta: EpisodeMeta = serde_json::from_str(json).map_err(|e| not_episode(path, format!("episode json: {e}")))?;
    Ok((meta, summary))
}

/// Reads the summary of an episode file without decoding its messages.
pub fn summarize(path: &Path) -> Result<EpisodeSummary, DataError> {
    let buf = read_bytes(path)?;
    let (meta, summary) = read_meta(path, &buf)?;
    let stats = summary.stats.as_ref().ok_or_else(|| not_episode(path, "no statistics"))?;
    let step_channel = summary.channels.values().find(|c| c.topic == "/bbsea/step").map(|c| c.id);
    let steps = step_channel.and_then(|id| stats.channel_message_counts.get(&id).copied()).unwrap_or(0);
    Ok(EpisodeSummary {
        path: path.to_path_buf(),
        bytes: buf.len() as u64,
        meta,
        steps,
        messages: stats.message_count,
        duration_s: stats.message_end_time.saturating_sub(stats.message_start_time) as f64 * 1e-9,
    })
}

/// Reads a whole episode: metadata, steps and every camera's images.
pub fn read_episode(path: &Path) -> Result<Episode, DataError> {
    let buf = read_bytes(path)?;
    let (meta, _) = read_meta(path, &buf)?;
    let mut steps: Vec<Step> = Vec::new();
    let mut images: Vec<(u64, CameraImage, bool)> = Vec::new();
    let stream = mcap::MessageStream::new(&buf).map_err(|e| mcap_error(path, e))?;
    for m in stream {
        let m = m.map_err(|e| mcap_error(path, e))?;
        let topic = m.channel.topic.as_str();
        if topic == "/bbsea/step" {
            let s: Step = serde_json::from_slice(&m.data)
                .map_err(|e| not_episode(path, format!("step at {} ns: {e}", m.log_time)))?;
            steps.push(s);
        } else if let Some(rest) = topic.strip_prefix("/camera/") {
            let Some((camera, what)) = rest.split_once('/') else { continue };
            if what != "rgb" && what != "depth" {
                continue;
            }
            let img = foxglove::schemas::RawImage::decode(m.data.as_ref())
                .map_err(|e| not_episode(path, format!("{topic}: {e}")))?;
            let n = (img.width * img.height) as usize;
            let mut ci = CameraImage {
                camera: camera.to_string(),
                width: img.width,
                height: img.height,
                rgb: Vec::new(),
                depth: Vec::new(),
            };
            if what == "rgb" {
                if img.encoding != "rgb8" || img.data.len() != 3 * n {
                    return Err(not_episode(path, format!("{topic}: expected rgb8 of {n} pixels")));
                }
                ci.rgb = img.data.to_vec();
            } else {
                if img.encoding != "32FC1" || img.data.len() != 4 * n {
                    return Err(not_episode(path, format!("{topic}: expected 32FC1 of {n} pixels")));
                }
                ci.depth = img.data.chunks_exact(4).map(|b| f32::from_le_bytes([b[0], b[1], b[2], b[3]])).collect();
            }
            images.push((m.log_time, ci, what == "rgb"));
        }
    }
    // Messages come in log-time order; attach each camera's images to the step of their time.
    for (t, img, is_rgb) in images {
        let Some(step) = steps.iter_mut().find(|s| (s.t * 1e9).round() as u64 == t) else {
            return Err(not_episode(path, format!("an image at {t} ns has no step")));
        };
        match step.images.iter_mut().find(|i| i.camera == img.camera) {
            Some(existing) if is_rgb => existing.rgb = img.rgb,
            Some(existing) => existing.depth = img.depth,
            None => step.images.push(img),
        }
    }
    for s in &steps {
        if s.images.iter().any(|i| i.rgb.is_empty() || i.depth.is_empty()) {
            return Err(not_episode(path, format!("the step at {:.3} s lacks an rgb or a depth image", s.t)));
        }
    }
    Ok(Episode { meta, steps })
}
