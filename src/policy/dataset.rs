//! Demonstrations as training samples: every episode file under a directory decoded one at a
//! time into compact tensors (u8 images, f32 poses), split into training and validation by
//! episode, normalisation statistics, and task-balanced batches with augmentation.

use std::ops::Range;
use std::path::{Path, PathBuf};
use std::sync::Arc;

use rand::Rng;
use tch::{Kind, Tensor};

use super::config::{ACTION, PROPRIO, PolicyConfig, RELEASE_CLASSES, release_features, releases_before};
use super::error::PolicyError;
use super::norm::Norm;
use super::scene::{HANDLED, SceneBatch, SceneObject, handled_objects, scene_objects};

/// One episode, ready to sample from.
pub struct Demo {
    /// Index into [`Dataset::tasks`].
    pub task: usize,
    /// The seed it was recorded at.
    pub seed: u64,
    /// The compressed frames of every episode of a dataset, end to end: one large block (in
    /// memory, so the frames that stay do not interleave on the heap with the transient buffers
    /// of decoding thousands of episodes, or in a file).
    store: Arc<FrameStore>,
    /// Per step, where its frame [4·cameras, S, S] u8 (RGB and depth scaled to 0–255 per
    /// camera) lies in `store`, zstd-compressed: rendered tabletops compress about 9×.
    spans: Vec<Range<usize>>,
    /// The shape of one frame: [4·cameras, S, S].
    frame_shape: [i64; 3],
    /// Measured tool pose per step (10-D, gap last).
    pub tcp: Vec<[f32; 10]>,
    /// The action per step.
    pub actions: Vec<[f32; 10]>,
    /// The objects of the scene graph sensed before the task (empty when not read).
    pub scene: Vec<SceneObject>,
    /// Which of them it grasps (or pushes) and lets go over ([`handled_objects`]).
    pub handled: [Option<usize>; HANDLED],
    /// The scene track: the objects sensed at recorded steps while it acted, in step order
    /// (empty unless read for [`PolicyConfig::scene_refresh`]).
    pub track: Vec<(usize, Vec<SceneObject>)>,
    /// The steps the body acted blind: from a perturbation to the retry that answered it, when
    /// the actions still went where the object had been; no chunk is trained across them.
    pub blind: Vec<Range<usize>>,
}

/// zstd level of the in-memory frames (fast; the frames are flat colours and smooth depth).
const FRAME_ZSTD_LEVEL: i32 = 1;

thread_local! {
    /// One zstd context per thread for each direction: a context per frame would allocate (and,
    /// above the malloc mmap threshold, map and fault in) its window every time.
    static FRAME_CODEC: std::cell::RefCell<Option<(zstd::bulk::Compressor<'static>, zstd::bulk::Decompressor<'static>)>> =
        const { std::cell::RefCell::new(None) };
}

/// Runs `f` with this thread's frame compressor and decompressor.
fn with_codec<T>(
    f: impl FnOnce(&mut zstd::bulk::Compressor<'static>, &mut zstd::bulk::Decompressor<'static>) -> std::io::Result<T>,
) -> std::io::Result<T> {
    FRAME_CODEC.with(|cell| {
        let mut slot = cell.borrow_mut();
        if slot.is_none() {
            *slot = Some((zstd::bulk::Compressor::new(FRAME_ZSTD_LEVEL)?, zstd::bulk::Decompressor::new()?));
        }
        match slot.as_mut() {
            Some((c, d)) => f(c, d),
            None => Err(std::io::Error::other("no zstd context")),
        }
    })
}

/// Where the compressed frames of a dataset lie once read.
pub enum FrameStore {
    /// One block on the heap.
    Memory(Vec<u8>),
    /// An unlinked temporary file read with positioned reads: the frames then stay in the
    /// kernel's page cache, which gives them back under memory pressure, instead of in the
    /// process's memory — what lets a collection larger than the RAM one wants to spend train.
    File(std::fs::File),
}

thread_local! {
    /// One read buffer per thread for frames that lie in a file.
    static FRAME_READ: std::cell::RefCell<Vec<u8>> = const { std::cell::RefCell::new(Vec::new()) };
}

impl FrameStore {
    /// Runs `f` on the bytes at `span`.
    fn with_span<T>(&self, span: Range<usize>, f: impl FnOnce(&[u8]) -> T) -> std::io::Result<T> {
        match self {
            FrameStore::Memory(block) => block
                .get(span.clone())
                .map(f)
                .ok_or_else(|| std::io::Error::other(format!("bytes {span:?} outside a {}-byte block", block.len()))),
            FrameStore::File(file) => FRAME_READ.with(|cell| {
                use std::os::unix::fs::FileExt;
                let mut buf = cell.borrow_mut();
                buf.resize(span.len(), 0);
                file.read_exact_at(&mut buf, span.start as u64)?;
                Ok(f(&buf))
            }),
        }
    }
}

/// Where frames go while a dataset is read: appended to a block in memory or to a file.
enum FrameSink {
    Memory(Vec<u8>),
    File { out: std::io::BufWriter<std::fs::File>, len: usize, dir: PathBuf },
}

impl FrameSink {
    /// A sink on the heap, or in an unlinked temporary file in `dir` (created if missing).
    fn new(dir: Option<&Path>) -> Result<FrameSink, PolicyError> {
        let Some(dir) = dir else { return Ok(FrameSink::Memory(Vec::new())) };
        let io = |e: std::io::Error| PolicyError::Data(format!("{}: a file for the frames: {e}", dir.display()));
        std::fs::create_dir_all(dir).map_err(io)?;
        let file = tempfile::tempfile_in(dir).map_err(io)?;
        Ok(FrameSink::File { out: std::io::BufWriter::with_capacity(1 << 20, file), len: 0, dir: dir.to_path_buf() })
    }

    /// Compresses a frame onto the end; returns where it lies.
    fn push(&mut self, bytes: &[u8]) -> Result<Range<usize>, PolicyError> {
        let packed =
            with_codec(|c, _| c.compress(bytes)).map_err(|e| PolicyError::Data(format!("compressing a frame: {e}")))?;
        match self {
            FrameSink::Memory(block) => {
                let start = block.len();
                block.extend_from_slice(&packed);
                Ok(start..block.len())
            }
            FrameSink::File { out, len, dir } => {
                use std::io::Write;
                out.write_all(&packed)
                    .map_err(|e| PolicyError::Data(format!("{}: writing the frames' file: {e}", dir.display())))?;
                let start = *len;
                *len += packed.len();
                Ok(start..*len)
            }
        }
    }

    /// The store of what was pushed.
    fn finish(self) -> Result<FrameStore, PolicyError> {
        match self {
            FrameSink::Memory(mut block) => {
                block.shrink_to_fit();
                Ok(FrameStore::Memory(block))
            }
            FrameSink::File { out, dir, .. } => out
                .into_inner()
                .map(FrameStore::File)
                .map_err(|e| PolicyError::Data(format!("{}: writing the frames' file: {}", dir.display(), e.error()))),
        }
    }
}

impl Demo {
    /// An episode from its frames `[T, 4·cameras, S, S]` u8, tool poses and actions.
    pub fn new(
        task: usize,
        seed: u64,
        frames: &Tensor,
        tcp: Vec<[f32; 10]>,
        actions: Vec<[f32; 10]>,
    ) -> Result<Demo, PolicyError> {
        let size = frames.size();
        let [t, c, h, w] = size[..] else {
            return Err(PolicyError::Data(format!("frames of shape {size:?}, not [T, C, S, S]")));
        };
        if t as usize != tcp.len() || t as usize != actions.len() {
            return Err(PolicyError::Data(format!("{t} frames for {} poses and {} actions", tcp.len(), actions.len())));
        }
        let mut store = FrameSink::new(None)?;
        let mut spans = Vec::with_capacity(t as usize);
        for k in 0..t {
            let bytes: Vec<u8> = frames.get(k).contiguous().view([-1]).try_into()?;
            spans.push(store.push(&bytes)?);
        }
        Ok(Demo {
            task,
            seed,
            store: Arc::new(store.finish()?),
            spans,
            frame_shape: [c, h, w],
            tcp,
            actions,
            scene: Vec::new(),
            handled: [None; HANDLED],
            track: Vec::new(),
            blind: Vec::new(),
        })
    }

    /// Whether a chunk of `chunk` actions predicted at step `t` stays clear of every blind span.
    pub fn trains_at(&self, t: usize, chunk: usize) -> bool {
        self.blind.iter().all(|b| t >= b.end || t + chunk <= b.start)
    }

    /// The objects as last sensed at or before step `t`: the scene track's latest entry, or
    /// the scene before the task.
    pub fn scene_at(&self, t: usize) -> &[SceneObject] {
        let k = self.track.partition_point(|(step, _)| *step <= t);
        if k == 0 { &self.scene } else { &self.track[k - 1].1 }
    }

    /// [`Demo::handled`] as indices into [`Demo::scene_at`]`(t)`: each handled object found
    /// there by its name (none where it is not sensed then).
    pub fn handled_at(&self, t: usize) -> [Option<usize>; HANDLED] {
        let now = self.scene_at(t);
        self.handled.map(|h| {
            let name = &self.scene.get(h?)?.name;
            now.iter().position(|o| &o.name == name)
        })
    }

    /// Steps in the episode.
    pub fn len(&self) -> usize {
        self.spans.len()
    }

    /// Whether it has no step.
    pub fn is_empty(&self) -> bool {
        self.spans.is_empty()
    }

    /// The frame of step `t` as [4·cameras, S, S] u8. Panics if `t` is not a step of the
    /// episode or its bytes do not decompress: both are bugs (the bytes were compressed in this
    /// process), never a state to train on as a black frame.
    pub fn frame(&self, t: usize) -> Tensor {
        let [c, h, w] = self.frame_shape;
        let n = (c * h * w) as usize;
        let span = self.spans.get(t).cloned();
        let span = span.unwrap_or_else(|| panic!("step {t} of a {}-step episode has no frame", self.spans.len()));
        let bytes = self
            .store
            .with_span(span, |packed| with_codec(|_, d| d.decompress(packed, n)))
            .and_then(|r| r)
            .unwrap_or_else(|e| panic!("frame {t} of episode seed {} does not decompress: {e}", self.seed));
        Tensor::from_slice(&bytes).view([c, h, w])
    }

    /// Bytes the compressed frames take.
    pub fn frame_bytes(&self) -> usize {
        self.spans.iter().map(ExactSizeIterator::len).sum()
    }

    /// The training target for the `k`-th action of the chunk predicted at step `t` (the last
    /// step's action past the end).
    pub fn target(&self, t: usize, k: usize) -> [f32; 10] {
        self.actions[(t + k).min(self.actions.len() - 1)]
    }
}

/// The blind spans of a recorded episode: from each perturbation's recorded step to the first
/// retry after it (none when no retry answered it).
fn blind_spans(meta: &crate::data::EpisodeMeta, steps: usize) -> Vec<Range<usize>> {
    let per_step = (1.0 / (meta.control_hz * crate::sim::PHYSICS_DT)).round().max(1.0) as u64;
    meta.perturbations
        .iter()
        .filter_map(|e| {
            let at = (e.step / per_step) as usize;
            let retry = meta.retries.iter().copied().find(|&r| r > at)?;
            Some(at.min(steps)..retry.min(steps))
        })
        .collect()
}

/// What to read.
#[derive(Clone, Debug, Default)]
pub struct DataSelection {
    /// Keep the first N tasks only, in the order of their suite (collect's `NNN-` folders), then
    /// by name.
    pub tasks_limit: Option<usize>,
    /// Keep the first N episodes (by seed) of each task only.
    pub demos_per_task: Option<usize>,
    /// Keep only these tasks.
    pub only_tasks: Option<Vec<String>>,
    /// Keep the compressed frames in an unlinked temporary file in this directory rather than
    /// in memory ([`FrameStore::File`]; `None`: in memory).
    pub frames_dir: Option<PathBuf>,
}

/// The demonstrations of a directory.
pub struct Dataset {
    /// Task descriptions, sorted.
    pub tasks: Vec<String>,
    /// Every episode.
    pub demos: Vec<Demo>,
    /// Training episodes per task (indices into `demos`).
    pub train: Vec<Vec<usize>>,
    /// Validation episodes.
    pub val: Vec<usize>,
    /// Normalisation over the training episodes.
    pub norm: Norm,
    /// The longest episode, steps.
    pub max_steps: usize,
    /// Per task, its rewordings (the original not among them): a training sample reads one of
    /// the task's wordings, the original included, each as likely (empty: the original only).
    pub wordings: Vec<Vec<String>>,
}

fn episode_files(dir: &Path, out: &mut Vec<PathBuf>) -> Result<(), PolicyError> {
    let entries = std::fs::read_dir(dir).map_err(|e| PolicyError::Data(format!("{}: {e}", dir.display())))?;
    let mut paths: Vec<PathBuf> = entries.filter_map(|e| e.ok().map(|e| e.path())).collect();
    paths.sort();
    for p in paths {
        if p.is_dir() {
            episode_files(&p, out)?;
        } else if p.extension().is_some_and(|e| e == "mcap") {
            out.push(p);
        }
    }
    Ok(())
}

fn stats(rows: &[[f32; 10]], dims: usize, floor: f32) -> (Vec<f32>, Vec<f32>) {
    let n = rows.len().max(1) as f64;
    let mean: Vec<f64> = (0..dims).map(|k| rows.iter().map(|r| r[k] as f64).sum::<f64>() / n).collect();
    let std: Vec<f32> = (0..dims)
        .map(|k| ((rows.iter().map(|r| (r[k] as f64 - mean[k]).powi(2)).sum::<f64>() / n).sqrt() as f32).max(floor))
        .collect();
    (mean.into_iter().map(|m| m as f32).collect(), std)
}

impl Dataset {
    /// Reads every episode under `dir` that matches `cfg`'s cameras and image size.
    pub fn load(
        dir: &Path,
        cfg: &PolicyConfig,
        sel: &DataSelection,
        val_fraction: f64,
    ) -> Result<Dataset, PolicyError> {
        Dataset::load_all(&[dir], cfg, sel, val_fraction)
    }

    /// Reads every episode under each of `dirs` (collections of the same or of other suites)
    /// that matches `cfg`'s cameras and image size; a task's place in the order `sel` limits by
    /// is its first collection's suite order.
    pub fn load_all(
        dirs: &[&Path],
        cfg: &PolicyConfig,
        sel: &DataSelection,
        val_fraction: f64,
    ) -> Result<Dataset, PolicyError> {
        let named = dirs.iter().map(|d| d.display().to_string()).collect::<Vec<_>>().join(", ");
        let mut files: Vec<(usize, PathBuf)> = Vec::new();
        for (k, dir) in dirs.iter().enumerate() {
            let mut found = Vec::new();
            episode_files(dir, &mut found)?;
            if found.is_empty() {
                return Err(PolicyError::Data(format!("{}: no .mcap episodes", dir.display())));
            }
            files.extend(found.into_iter().map(|f| (k, f)));
        }
        // First pass on summaries: which tasks and seeds, without decoding images.
        let mut metas = Vec::new();
        let mut collection = Vec::new();
        for (k, f) in &files {
            let s = crate::data::summarize(f).map_err(|e| PolicyError::Data(e.to_string()))?;
            metas.push((f.clone(), s.meta.task.clone(), s.meta.seed));
            collection.push(*k);
        }
        // Suite order: the collection, then the index collect puts in front of a task's folder name.
        let order = |p: &Path| -> usize {
            p.parent()
                .and_then(|d| d.file_name())
                .and_then(|n| n.to_str())
                .and_then(|n| n.split('-').next())
                .and_then(|k| k.parse().ok())
                .unwrap_or(usize::MAX)
        };
        let mut ranked: Vec<(usize, usize, String)> =
            metas.iter().zip(&collection).map(|(m, k)| (*k, order(&m.0), m.1.clone())).collect();
        ranked.sort();
        let mut tasks: Vec<String> = Vec::new();
        for (_, _, t) in ranked {
            if !tasks.contains(&t) {
                tasks.push(t);
            }
        }
        if let Some(only) = &sel.only_tasks {
            tasks.retain(|t| only.contains(t));
        }
        if let Some(n) = sel.tasks_limit {
            tasks.truncate(n);
        }
        tasks.sort();
        if tasks.is_empty() {
            return Err(PolicyError::Data(format!("{named}: no episodes of the selected tasks")));
        }
        metas.sort_by(|a, b| (a.1.as_str(), a.2).cmp(&(b.1.as_str(), b.2)));
        /// Task, seed, frames, tool poses, actions, and the scene sensed before and after.
        type Pending = (
            usize,
            u64,
            Vec<Range<usize>>,
            Vec<[f32; 10]>,
            Vec<[f32; 10]>,
            (Vec<SceneObject>, Vec<SceneObject>),
            (Vec<(usize, Vec<SceneObject>)>, Vec<Range<usize>>),
        );
        let mut pending: Vec<Pending> = Vec::new();
        let mut store = FrameSink::new(sel.frames_dir.as_deref())?;
        let mut per_task = vec![0usize; tasks.len()];
        let s = cfg.image_size;
        for (path, task, seed) in metas {
            let Ok(ti) = tasks.binary_search(&task) else { continue };
            if sel.demos_per_task.is_some_and(|n| per_task[ti] >= n) {
                continue;
            }
            let e = crate::data::read_episode(&path).map_err(|e| PolicyError::Data(e.to_string()))?;
            if e.steps.is_empty() {
                continue;
            }
            // Frame by frame, compressed as soon as built: no whole-episode buffer.
            let mut spans = Vec::with_capacity(e.steps.len());
            let mut bytes = Vec::with_capacity(cfg.cameras.len() * 4 * (s * s) as usize);
            for st in &e.steps {
                bytes.clear();
                for cam in &cfg.cameras {
                    let img = st
                        .images
                        .iter()
                        .find(|i| &i.camera == cam)
                        .ok_or_else(|| PolicyError::Data(format!("{}: no '{cam}' camera", path.display())))?;
                    if img.width as i64 != s || img.height as i64 != s {
                        return Err(PolicyError::Data(format!(
                            "{}: {}×{} images, the policy takes {s}×{s} (train --image-size)",
                            path.display(),
                            img.width,
                            img.height
                        )));
                    }
                    for c in 0..3 {
                        bytes.extend(img.rgb.iter().skip(c).step_by(3));
                    }
                    bytes.extend(
                        img.depth.iter().map(|d| ((*d as f64 / cfg.depth_max_m).clamp(0.0, 1.0) * 255.0).round() as u8),
                    );
                }
                spans.push(store.push(&bytes)?);
            }
            let track = if cfg.scene_refresh {
                if e.meta.scene_track.is_empty() {
                    return Err(PolicyError::Data(format!(
                        "{}: no scene track (policy.scene_refresh trains on one: collect with a recipe whose collect.scene_every is above 0)",
                        path.display()
                    )));
                }
                e.meta
                    .scene_track
                    .iter()
                    .map(|s| {
                        scene_objects(&s.graph).map(|o| (s.step, o)).map_err(|err| {
                            PolicyError::Data(format!("{}: scene track step {}: {err}", path.display(), s.step))
                        })
                    })
                    .collect::<Result<Vec<_>, _>>()?
            } else {
                Vec::new()
            };
            let blind = blind_spans(&e.meta, e.steps.len());
            let tcp = e.steps.iter().map(|x| x.tcp.map(|v| v as f32)).collect();
            let actions = e.steps.iter().map(|x| x.action.map(|v| v as f32)).collect();
            let scene = if cfg.scene_slots > 0 {
                let first = e.meta.graphs.first().ok_or_else(|| {
                    PolicyError::Data(format!(
                        "{}: no scene graph before the task (the scene attention needs one)",
                        path.display()
                    ))
                })?;
                let read = |text: &str| {
                    scene_objects(text).map_err(|err| PolicyError::Data(format!("{}: {err}", path.display())))
                };
                let after = match &e.meta.graphs[1..] {
                    [.., last] => read(last)?,
                    [] => Vec::new(),
                };
                (read(first)?, after)
            } else {
                (Vec::new(), Vec::new())
            };
            pending.push((ti, seed, spans, tcp, actions, scene, (track, blind)));
            per_task[ti] += 1;
        }
        let store = Arc::new(store.finish()?);
        let frame_shape = [4 * cfg.cameras.len() as i64, s, s];
        let demos: Vec<Demo> = pending
            .into_iter()
            .map(|(task, seed, spans, tcp, actions, (scene, after), (track, blind))| Demo {
                handled: handled_objects(&actions, &scene, &after),
                task,
                seed,
                store: Arc::clone(&store),
                spans,
                frame_shape,
                tcp,
                actions,
                scene,
                track,
                blind,
            })
            .collect();
        // Validation: every k-th episode of a task with enough of them.
        let mut train = vec![Vec::new(); tasks.len()];
        let mut val = Vec::new();
        let every = if val_fraction > 0.0 { (1.0 / val_fraction).round().max(2.0) as usize } else { usize::MAX };
        let mut seen = vec![0usize; tasks.len()];
        for (i, d) in demos.iter().enumerate() {
            seen[d.task] += 1;
            if per_task[d.task] >= 4 && seen[d.task].is_multiple_of(every) {
                val.push(i);
            } else {
                train[d.task].push(i);
            }
        }
        let rows_p: Vec<[f32; 10]> = train.iter().flatten().flat_map(|&i| demos[i].tcp.iter().copied()).collect();
        let rows_a: Vec<[f32; 10]> = train.iter().flatten().flat_map(|&i| demos[i].actions.iter().copied()).collect();
        let (pm, ps) = stats(&rows_p, PROPRIO as usize, 0.02);
        let (am, as_) = stats(&rows_a, 9, 0.02);
        let action_min: Vec<f32> = (0..9).map(|k| rows_a.iter().map(|r| r[k]).fold(f32::INFINITY, f32::min)).collect();
        let action_max: Vec<f32> =
            (0..9).map(|k| rows_a.iter().map(|r| r[k]).fold(f32::NEG_INFINITY, f32::max)).collect();
        let max_steps = demos.iter().map(|d| d.tcp.len()).max().unwrap_or(0);
        Ok(Dataset {
            wordings: vec![Vec::new(); tasks.len()],
            tasks,
            demos,
            train,
            val,
            norm: Norm { proprio_mean: pm, proprio_std: ps, action_mean: am, action_std: as_, action_min, action_max },
            max_steps,
        })
    }

    /// Gives each task its rewordings from `by_task` (a task without any keeps its original
    /// only); returns how many tasks got some.
    pub fn set_wordings(&mut self, by_task: &std::collections::BTreeMap<String, Vec<String>>) -> usize {
        for (t, w) in self.tasks.iter().zip(self.wordings.iter_mut()) {
            *w = by_task.get(t).cloned().unwrap_or_default();
            w.retain(|x| x != t);
            w.sort();
            w.dedup();
        }
        self.wordings.iter().filter(|w| !w.is_empty()).count()
    }

    /// [`Dataset::set_wordings`] from the collections in `dirs` (each `DIR/rewordings.json`,
    /// an error naming a directory without one); returns how many tasks got some.
    pub fn read_wordings(&mut self, dirs: &[&Path]) -> Result<usize, PolicyError> {
        let by_task = crate::data::collection_rewordings(dirs).map_err(|e| PolicyError::Data(e.to_string()))?;
        Ok(self.set_wordings(&by_task))
    }

    /// Every wording of every task, the originals first.
    pub fn all_wordings(&self) -> Vec<String> {
        self.tasks.iter().cloned().chain(self.wordings.iter().flatten().cloned()).collect()
    }

    /// Bytes the compressed frames of every episode take in memory.
    pub fn frame_bytes(&self) -> usize {
        self.demos.iter().map(Demo::frame_bytes).sum()
    }

    /// The distinct names of the sensed objects of every episode and of its scene track (where
    /// a state in a name changes: "drawer (open)"), sorted (empty when the scenes were not read).
    pub fn scene_names(&self) -> Vec<String> {
        let mut names: Vec<String> = self
            .demos
            .iter()
            .flat_map(|d| d.scene.iter().chain(d.track.iter().flat_map(|(_, objects)| objects)).map(|o| o.name.clone()))
            .collect();
        names.sort();
        names.dedup();
        names
    }

    /// Every demonstration's task as a policy with `cfg` encodes it in its scene
    /// ([`PolicyConfig::task_text`]: without its sensed objects' names and/or articles), once
    /// each (empty when `cfg` encodes tasks as written).
    pub fn task_texts(&self, cfg: &PolicyConfig) -> Vec<String> {
        if !cfg.rewrites_tasks() {
            return Vec::new();
        }
        let mut bare: Vec<String> = self
            .demos
            .iter()
            .map(|d| {
                let names: Vec<&str> = d.scene.iter().map(|o| o.name.as_str()).collect();
                cfg.task_text(&self.tasks[d.task], &names)
            })
            .collect();
        bare.sort();
        bare.dedup();
        bare
    }

    /// One line: episodes, tasks, training samples, validation episodes, compressed frames.
    pub fn summary(&self) -> String {
        format!(
            "{} episodes of {} tasks ({} training samples, {} validation episodes; frames {:.0} MB compressed)",
            self.demos.len(),
            self.tasks.len(),
            self.train_samples(),
            self.val.len(),
            self.frame_bytes() as f64 / 1e6
        )
    }

    /// Training samples (steps of training episodes).
    pub fn train_samples(&self) -> usize {
        self.train.iter().flatten().map(|&i| self.demos[i].tcp.len()).sum()
    }
}

/// A batch: images [B, 4·cams, crop, crop] in [0, 1], proprioception [B, history·10], the
/// release classes [B, 4 or 0], targets [B, chunk, 10] (9 normalised values, gripper 0/1) and
/// the tasks.
pub struct Batch {
    /// Images.
    pub images: Tensor,
    /// Proprioception.
    pub proprio: Tensor,
    /// The release classes of each sample's step ([`PolicyConfig::release_count`]; [B, 0]
    /// without).
    pub releases: Tensor,
    /// Targets.
    pub target: Tensor,
    /// Task per row.
    pub tasks: Vec<String>,
    /// Each sample's sensed objects, for a configuration with a scene attention (else empty).
    pub scene: SceneBatch,
}

/// Normalised proprioception of a history of tool poses (oldest first).
pub fn proprio_row(norm: &Norm, history: &[[f32; 10]]) -> Vec<f32> {
    history
        .iter()
        .flat_map(|r| (0..PROPRIO as usize).map(move |k| (r[k] - norm.proprio_mean[k]) / norm.proprio_std[k]))
        .collect()
}

/// Draws a batch: a task uniformly, then an episode and a step of it (`val`: from the
/// validation episodes). `augment` crops at random and jitters colours.
pub fn sample_batch(
    d: &Dataset,
    cfg: &PolicyConfig,
    rng: &mut impl Rng,
    batch: usize,
    val: bool,
    augment: bool,
) -> Option<Batch> {
    let tasks_with: Vec<usize> = (0..d.tasks.len()).filter(|&t| !d.train[t].is_empty()).collect();
    if tasks_with.is_empty() || (val && d.val.is_empty()) {
        return None;
    }
    let (s, c) = (cfg.image_size, cfg.crop);
    let affine: Vec<(f32, f32)> = (0..9).map(|j| d.norm.action_affine(j, cfg.action_scaling)).collect();
    let mut imgs = Vec::with_capacity(batch);
    let mut proprio = Vec::with_capacity(batch * (cfg.history * PROPRIO) as usize);
    let mut releases = Vec::new();
    let mut target = Vec::with_capacity(batch * (cfg.chunk * ACTION) as usize);
    let mut tasks = Vec::with_capacity(batch);
    let mut gains = Vec::with_capacity(batch);
    let mut scenes: Vec<&[SceneObject]> = Vec::with_capacity(batch);
    let mut handled = Vec::with_capacity(batch);
    for _ in 0..batch {
        let di = if val {
            d.val[rng.random_range(0..d.val.len())]
        } else {
            let t = tasks_with[rng.random_range(0..tasks_with.len())];
            d.train[t][rng.random_range(0..d.train[t].len())]
        };
        let demo = &d.demos[di];
        let n = demo.tcp.len();
        let mut t = rng.random_range(0..n);
        for _ in 0..64 {
            if demo.trains_at(t, cfg.chunk as usize) {
                break;
            }
            t = rng.random_range(0..n);
        }
        let (ox, oy) = if augment {
            (rng.random_range(0..=s - c), rng.random_range(0..=s - c))
        } else {
            ((s - c) / 2, (s - c) / 2)
        };
        imgs.push(demo.frame(t).narrow(1, oy, c).narrow(2, ox, c));
        let hist: Vec<[f32; 10]> = (0..cfg.history as usize).rev().map(|h| demo.tcp[t.saturating_sub(h)]).collect();
        proprio.extend(proprio_row(&d.norm, &hist));
        if cfg.release_count {
            releases.extend(release_features(releases_before(&demo.actions, t)));
        }
        for k in 0..cfg.chunk as usize {
            let a = demo.target(t, k);
            for (v, (offset, scale)) in a.iter().zip(&affine) {
                target.push((v - offset) / scale);
            }
            target.push(if a[9] > 0.5 { 1.0 } else { 0.0 });
        }
        let other = &d.wordings[demo.task];
        let k = if augment && !other.is_empty() { rng.random_range(0..=other.len()) } else { 0 };
        tasks.push(if k == 0 { d.tasks[demo.task].clone() } else { other[k - 1].clone() });
        if cfg.scene_refresh {
            scenes.push(demo.scene_at(t));
            handled.push(demo.handled_at(t));
        } else {
            scenes.push(&demo.scene);
            handled.push(demo.handled);
        }
        gains.push(if augment { rng.random_range(0.8f32..1.2) } else { 1.0 });
    }
    let b = batch as i64;
    let mut images = Tensor::stack(&imgs, 0).to_kind(Kind::Float) / 255.0;
    if augment {
        // Colour jitter: a brightness gain per sample on the RGB channels only.
        let cams = cfg.cameras.len() as i64;
        let mut mask = vec![0f32; (4 * cams) as usize];
        for k in 0..cams as usize {
            for ch in 0..3 {
                mask[4 * k + ch] = 1.0;
            }
        }
        let g = Tensor::from_slice(&gains).view([b, 1, 1, 1]);
        let m = Tensor::from_slice(&mask).view([1, 4 * cams, 1, 1]);
        let gain: Tensor = (g - 1.0) * &m + 1.0;
        images = (&images * &gain).clamp(0.0, 1.0);
    }
    Some(Batch {
        images,
        proprio: Tensor::from_slice(&proprio).view([b, cfg.history * PROPRIO]),
        releases: Tensor::from_slice(&releases).view([b, if cfg.release_count { RELEASE_CLASSES } else { 0 }]),
        target: Tensor::from_slice(&target).view([b, cfg.chunk, ACTION]),
        tasks,
        scene: if cfg.scene_slots > 0 {
            SceneBatch::new(&scenes, &d.norm, cfg.action_scaling).with_handled(&handled)
        } else {
            SceneBatch::default()
        },
    })
}
