//! Task diversity (`bbsea analyze diversity`, paper appendix B): pairwise distances between task
//! descriptions, their mean per scene, per task file and overall, k-means clusters, and a 2-D
//! classical MDS embedding of the distance matrix with the area each task file spans in it.
//!
//! The distance is the cosine distance of TF-IDF word vectors by default — it sees words, not
//! meaning, so "put" and "place" are as far apart as "put" and "open" — or of the pretrained
//! sentence encoder's vectors ([`diversity_of`] with [`sentence_vectors`]).

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use nalgebra::{DMatrix, SymmetricEigen};
use rand::{Rng, SeedableRng};
use serde::Serialize;

use super::EvalError;

/// A task and where it came from.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct TaskText {
    /// The task in words.
    pub task: String,
    /// Its scene's name.
    pub scene: String,
    /// The file it was read from (its stem).
    pub source: String,
}

/// How the distances were measured, by default.
pub const METHOD: &str = "TF-IDF cosine distance (word level; no sentence encoder)";
/// How they were measured with the sentence encoder.
pub const SENTENCE_METHOD: &str = "cosine distance of all-MiniLM-L6-v2 sentence vectors";

/// The sentence encoder's unit vectors of the tasks.
pub fn sentence_vectors(
    tasks: &[TaskText],
    encoder: &crate::policy::SentenceEncoder,
) -> Result<Vec<Vec<f64>>, EvalError> {
    let texts: Vec<&str> = tasks.iter().map(|t| t.task.as_str()).collect();
    let e = encoder.embed(&texts).map_err(|e| EvalError::Suite(format!("sentence encoder: {e}")))?;
    (0..texts.len() as i64)
        .map(|i| {
            Vec::<f32>::try_from(e.get(i))
                .map(|v| v.into_iter().map(f64::from).collect())
                .map_err(|e| EvalError::Suite(format!("sentence encoder: {e}")))
        })
        .collect()
}

/// Reads the tasks of suites (`suites/*.json`), task files of `bbsea propose`, and `run.json`
/// of `collect` or the main job. Duplicates within a file are kept once.
pub fn load_tasks(paths: &[PathBuf]) -> Result<Vec<TaskText>, EvalError> {
    let mut out = Vec::new();
    for p in paths {
        let text = std::fs::read_to_string(p).map_err(|source| EvalError::Io { path: p.clone(), source })?;
        let v: serde_json::Value =
            serde_json::from_str(&text).map_err(|e| EvalError::Suite(format!("{}: not JSON: {e}", p.display())))?;
        let source = p.file_stem().map(|s| s.to_string_lossy().to_string()).unwrap_or_default();
        let source = match source.as_str() {
            "run" | "tasks" => p
                .parent()
                .and_then(|d| d.file_name())
                .map(|d| format!("{}/{source}", d.to_string_lossy()))
                .unwrap_or(source),
            _ => source,
        };
        let file_scene = v
            .get("scene")
            .and_then(|s| s.get("name"))
            .and_then(|n| n.as_str())
            .or_else(|| v.get("suite").and_then(|s| s.as_str()))
            .unwrap_or(&source)
            .to_string();
        let Some(tasks) = v.get("tasks").and_then(|t| t.as_array()) else {
            return Err(EvalError::Suite(format!("{}: no \"tasks\" array", p.display())));
        };
        let mut seen = std::collections::BTreeSet::new();
        for (i, t) in tasks.iter().enumerate() {
            let (task, scene) = match t {
                serde_json::Value::String(s) => (s.clone(), file_scene.clone()),
                serde_json::Value::Object(o) => {
                    let task = o.get("task").and_then(|x| x.as_str()).ok_or_else(|| {
                        EvalError::Suite(format!("{}: tasks[{i}] has no \"task\" string", p.display()))
                    })?;
                    let scene = match o.get("scene") {
                        Some(serde_json::Value::String(s)) => {
                            Path::new(s).file_stem().map(|x| x.to_string_lossy().to_string()).unwrap_or(s.clone())
                        }
                        Some(serde_json::Value::Object(s)) => {
                            s.get("name").and_then(|n| n.as_str()).unwrap_or(&file_scene).to_string()
                        }
                        _ => file_scene.clone(),
                    };
                    (task.to_string(), scene)
                }
                _ => {
                    return Err(EvalError::Suite(format!(
                        "{}: tasks[{i}] is neither a string nor a task",
                        p.display()
                    )));
                }
            };
            if seen.insert(task.clone()) {
                out.push(TaskText { task, scene, source: source.clone() });
            }
        }
    }
    if out.len() < 2 {
        return Err(EvalError::Suite(format!("{} task(s): diversity needs at least two", out.len())));
    }
    Ok(out)
}

/// The measurement.
#[derive(Clone, Debug, Serialize)]
pub struct Diversity {
    /// How distances were measured.
    pub method: String,
    /// The tasks, in input order.
    pub tasks: Vec<TaskText>,
    /// Pairwise distances, `distances[i][j]`, in [0, 1] (to 4 decimals).
    pub distances: Vec<Vec<f64>>,
    /// Mean pairwise distance and task count per scene (scenes with at least two tasks).
    pub per_scene: Vec<(String, f64, usize)>,
    /// Mean pairwise distance, task count and area spanned in the MDS plane per task file.
    pub per_source: Vec<(String, f64, usize, f64)>,
    /// Mean pairwise distance of all tasks.
    pub overall: f64,
    /// Cluster of each task.
    pub clusters: Vec<usize>,
    /// Per cluster, its medoid: the member with the least distance to the others (its name in
    /// the plot).
    pub cluster_names: Vec<String>,
    /// The 2-D MDS coordinates of each task.
    pub mds: Vec<[f64; 2]>,
    /// Share of the distances' variance the two MDS axes keep (of the positive eigenvalues).
    pub mds_kept: f64,
}

fn words(s: &str) -> Vec<String> {
    s.to_lowercase()
        .split(|c: char| !c.is_alphanumeric())
        .filter(|w| !w.is_empty() && !matches!(*w, "the" | "a" | "an" | "of" | "to" | "and"))
        .map(str::to_string)
        .collect()
}

/// Unit-length TF-IDF vectors of the texts (smoothed idf, `ln((1 + n) / (1 + df)) + 1`).
pub fn tfidf(texts: &[String]) -> Vec<Vec<f64>> {
    let docs: Vec<Vec<String>> = texts.iter().map(|t| words(t)).collect();
    let mut vocab: BTreeMap<&str, usize> = BTreeMap::new();
    for d in &docs {
        for w in d {
            let n = vocab.len();
            vocab.entry(w.as_str()).or_insert(n);
        }
    }
    let mut df = vec![0.0; vocab.len()];
    for d in &docs {
        let mut seen: Vec<usize> = d.iter().filter_map(|w| vocab.get(w.as_str()).copied()).collect();
        seen.sort_unstable();
        seen.dedup();
        for i in seen {
            df[i] += 1.0;
        }
    }
    let n = docs.len() as f64;
    docs.iter()
        .map(|d| {
            let mut v = vec![0.0; vocab.len()];
            for w in d {
                if let Some(&i) = vocab.get(w.as_str()) {
                    v[i] += 1.0;
                }
            }
            for (i, x) in v.iter_mut().enumerate() {
                *x *= ((1.0 + n) / (1.0 + df[i])).ln() + 1.0;
            }
            let norm = v.iter().map(|x| x * x).sum::<f64>().sqrt();
            if norm > 0.0 {
                v.iter_mut().for_each(|x| *x /= norm);
            }
            v
        })
        .collect()
}

fn cosine_distance(a: &[f64], b: &[f64]) -> f64 {
    (1.0 - a.iter().zip(b).map(|(x, y)| x * y).sum::<f64>()).clamp(0.0, 1.0)
}

/// k-means on unit vectors (k-means++ seeding from `seed`, Lloyd's iterations to convergence):
/// the cluster of each vector.
pub fn kmeans(x: &[Vec<f64>], k: usize, seed: u64) -> Vec<usize> {
    let n = x.len();
    let k = k.clamp(1, n.max(1));
    if n == 0 {
        return Vec::new();
    }
    let d2 = |a: &[f64], b: &[f64]| a.iter().zip(b).map(|(p, q)| (p - q) * (p - q)).sum::<f64>();
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
    let mut centres = vec![x[rng.random_range(0..n)].clone()];
    while centres.len() < k {
        let w: Vec<f64> = x.iter().map(|p| centres.iter().map(|c| d2(p, c)).fold(f64::MAX, f64::min)).collect();
        let total: f64 = w.iter().sum();
        if total <= 0.0 {
            break;
        }
        let mut r = rng.random::<f64>() * total;
        let mut pick = n - 1;
        for (i, wi) in w.iter().enumerate() {
            if r < *wi {
                pick = i;
                break;
            }
            r -= wi;
        }
        centres.push(x[pick].clone());
    }
    let mut assign = vec![usize::MAX; n];
    for _ in 0..300 {
        let next: Vec<usize> = x
            .iter()
            .map(|p| (0..centres.len()).min_by(|&a, &b| d2(p, &centres[a]).total_cmp(&d2(p, &centres[b]))).unwrap_or(0))
            .collect();
        if next == assign {
            break;
        }
        assign = next;
        for (c, centre) in centres.iter_mut().enumerate() {
            let members: Vec<&Vec<f64>> = x.iter().zip(&assign).filter(|(_, a)| **a == c).map(|(p, _)| p).collect();
            if members.is_empty() {
                continue;
            }
            for (j, v) in centre.iter_mut().enumerate() {
                *v = members.iter().map(|m| m[j]).sum::<f64>() / members.len() as f64;
            }
        }
    }
    assign
}

/// Classical (Torgerson) MDS of a distance matrix into 2-D, and the share of the positive
/// eigenvalues' sum its two axes keep. Axis signs are fixed (largest |coordinate| positive) so
/// the plot is the same on every machine.
pub fn mds2(d: &[Vec<f64>]) -> (Vec<[f64; 2]>, f64) {
    let n = d.len();
    let sq = DMatrix::from_fn(n, n, |i, j| d[i][j] * d[i][j]);
    let j = DMatrix::identity(n, n) - DMatrix::from_element(n, n, 1.0 / n as f64);
    let b = -0.5 * &j * sq * &j;
    let eig = SymmetricEigen::new(b);
    let mut order: Vec<usize> = (0..n).collect();
    order.sort_by(|&a, &b| eig.eigenvalues[b].total_cmp(&eig.eigenvalues[a]));
    let positive: f64 = eig.eigenvalues.iter().filter(|v| **v > 0.0).sum();
    let mut out = vec![[0.0; 2]; n];
    let mut kept = 0.0;
    for (axis, &e) in order.iter().take(2).enumerate() {
        let lambda = eig.eigenvalues[e].max(0.0);
        kept += lambda;
        let col = eig.eigenvectors.column(e);
        let big = (0..n).max_by(|&a, &b| col[a].abs().total_cmp(&col[b].abs())).unwrap_or(0);
        let sign = if col[big] < 0.0 { -1.0 } else { 1.0 };
        for (i, p) in out.iter_mut().enumerate() {
            p[axis] = sign * col[i] * lambda.sqrt();
        }
    }
    (out, if positive > 0.0 { kept / positive } else { 0.0 })
}

/// Area of the convex hull of 2-D points (monotone chain).
pub fn hull_area(points: &[[f64; 2]]) -> f64 {
    let mut p: Vec<[f64; 2]> = points.to_vec();
    p.sort_by(|a, b| a[0].total_cmp(&b[0]).then(a[1].total_cmp(&b[1])));
    p.dedup();
    if p.len() < 3 {
        return 0.0;
    }
    let cross = |o: [f64; 2], a: [f64; 2], b: [f64; 2]| (a[0] - o[0]) * (b[1] - o[1]) - (a[1] - o[1]) * (b[0] - o[0]);
    let mut hull: Vec<[f64; 2]> = Vec::new();
    for pass in 0..2 {
        let start = hull.len();
        let it: Box<dyn Iterator<Item = &[f64; 2]>> =
            if pass == 0 { Box::new(p.iter()) } else { Box::new(p.iter().rev()) };
        for &q in it {
            while hull.len() >= start + 2 && cross(hull[hull.len() - 2], hull[hull.len() - 1], q) <= 0.0 {
                hull.pop();
            }
            hull.push(q);
        }
        hull.pop();
    }
    let m = hull.len();
    (0..m).map(|i| hull[i][0] * hull[(i + 1) % m][1] - hull[(i + 1) % m][0] * hull[i][1]).sum::<f64>().abs() / 2.0
}

fn mean_pairwise(d: &[Vec<f64>], idx: &[usize]) -> f64 {
    let mut s = 0.0;
    let mut n = 0usize;
    for (a, &i) in idx.iter().enumerate() {
        for &j in &idx[a + 1..] {
            s += d[i][j];
            n += 1;
        }
    }
    if n == 0 { 0.0 } else { s / n as f64 }
}

/// Measures the diversity of `tasks` on TF-IDF vectors with `k` clusters (k-means seeded by
/// `seed`).
pub fn diversity(tasks: Vec<TaskText>, k: usize, seed: u64) -> Result<Diversity, EvalError> {
    let texts: Vec<String> = tasks.iter().map(|t| t.task.clone()).collect();
    let vecs = tfidf(&texts);
    diversity_of(tasks, vecs, METHOD, k, seed)
}

/// Measures the diversity of `tasks` on the given unit vectors (one per task), described by
/// `method`.
pub fn diversity_of(
    tasks: Vec<TaskText>,
    vecs: Vec<Vec<f64>>,
    method: &str,
    k: usize,
    seed: u64,
) -> Result<Diversity, EvalError> {
    if vecs.len() != tasks.len() {
        return Err(EvalError::Suite(format!("{} vectors for {} tasks", vecs.len(), tasks.len())));
    }
    if tasks.len() < 2 {
        return Err(EvalError::Suite("diversity needs at least two tasks".into()));
    }
    if k == 0 {
        return Err(EvalError::Suite("--clusters must be at least 1".into()));
    }
    let n = tasks.len();
    let distances: Vec<Vec<f64>> = (0..n)
        .map(|i| (0..n).map(|j| if i == j { 0.0 } else { cosine_distance(&vecs[i], &vecs[j]) }).collect())
        .collect();
    let all: Vec<usize> = (0..n).collect();
    let group = |key: &dyn Fn(&TaskText) -> String| {
        let mut m: BTreeMap<String, Vec<usize>> = BTreeMap::new();
        for (i, t) in tasks.iter().enumerate() {
            m.entry(key(t)).or_default().push(i);
        }
        m
    };
    let per_scene = group(&|t| t.scene.clone())
        .into_iter()
        .filter(|(_, idx)| idx.len() >= 2)
        .map(|(s, idx)| (s, mean_pairwise(&distances, &idx), idx.len()))
        .collect();
    let (mds, mds_kept) = mds2(&distances);
    let per_source = group(&|t| t.source.clone())
        .into_iter()
        .map(|(s, idx)| {
            let pts: Vec<[f64; 2]> = idx.iter().map(|&i| mds[i]).collect();
            (s, mean_pairwise(&distances, &idx), idx.len(), hull_area(&pts))
        })
        .collect();
    let clusters = kmeans(&vecs, k, seed);
    let k_found = clusters.iter().copied().max().map_or(0, |m| m + 1);
    let cluster_names = (0..k_found)
        .map(|c| {
            let members: Vec<usize> = (0..n).filter(|&i| clusters[i] == c).collect();
            members
                .iter()
                .copied()
                .min_by(|&a, &b| {
                    let s = |i: usize| members.iter().map(|&j| distances[i][j]).sum::<f64>();
                    s(a).total_cmp(&s(b))
                })
                .map(|i| tasks[i].task.clone())
                .unwrap_or_default()
        })
        .collect();
    let overall = mean_pairwise(&distances, &all);
    let round = |v: f64| (v * 1e4).round() / 1e4;
    let distances = distances.into_iter().map(|r| r.into_iter().map(round).collect()).collect();
    Ok(Diversity {
        method: method.into(),
        overall,
        tasks,
        distances,
        per_scene,
        per_source,
        clusters,
        cluster_names,
        mds,
        mds_kept,
    })
}

impl Diversity {
    /// The figures and the clusters with their members.
    pub fn to_markdown(&self) -> String {
        let mut s = format!(
            "Distance: {}. {} tasks; mean pairwise distance **{:.3}**; MDS keeps {:.0} % of the variance.\n\n",
            self.method,
            self.tasks.len(),
            self.overall,
            100.0 * self.mds_kept
        );
        s.push_str(
            "| task file | tasks | mean pairwise distance | area spanned in the MDS plane |\n|---|---:|---:|---:|\n",
        );
        for (src, m, n, area) in &self.per_source {
            s.push_str(&format!("| {} | {n} | {m:.3} | {area:.3} |\n", super::md_cell(src)));
        }
        s.push_str("\n| scene | tasks | mean pairwise distance |\n|---|---:|---:|\n");
        for (sc, m, n) in &self.per_scene {
            s.push_str(&format!("| {} | {n} | {m:.3} |\n", super::md_cell(sc)));
        }
        s.push_str("\n| cluster | tasks | members |\n|---|---:|---|\n");
        for (c, name) in self.cluster_names.iter().enumerate() {
            let members: Vec<&str> =
                self.tasks.iter().zip(&self.clusters).filter(|(_, k)| **k == c).map(|(t, _)| t.task.as_str()).collect();
            s.push_str(&format!(
                "| {} ({}) | {} | {} |\n",
                c + 1,
                super::md_cell(name),
                members.len(),
                super::md_cell(&members.join("; "))
            ));
        }
        s
    }

    /// The MDS points for a scatter plot: `(x, y, cluster)`.
    pub fn points(&self) -> Vec<(f64, f64, usize)> {
        self.mds.iter().zip(&self.clusters).map(|(p, c)| (p[0], p[1], *c)).collect()
    }

    /// Writes `diversity.json` and `diversity.md` into `dir`.
    pub fn write(&self, dir: &Path) -> Result<(), EvalError> {
        super::write_json_and_markdown(dir, "diversity", self, &self.to_markdown())
    }
}
