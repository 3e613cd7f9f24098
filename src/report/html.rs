//! The report's content as sections of blocks, rendered twice: to one self-contained HTML page
//! (images as data URIs) and to Markdown (images as files beside it).

use std::collections::{BTreeMap, BTreeSet};
use std::io::Cursor;
use std::path::{Path, PathBuf};

use base64::Engine;

use super::inputs::Inputs;
use super::{ReportError, io_err, plot};
use crate::collect::{SETTLE_S, reset_settled};
use crate::eval::{TaskText, diversity};
use crate::sense::{Camera, observe};
use crate::sim::SceneSpec;

/// A picture of the report.
#[derive(Clone, Debug)]
pub struct Figure {
    /// Its file name in `report/` (the Markdown's copy).
    pub file: String,
    /// What it shows.
    pub caption: String,
    /// SVG text or PNG bytes.
    pub image: Image,
}

/// An image's bytes.
#[derive(Clone, Debug)]
pub enum Image {
    /// SVG text.
    Svg(String),
    /// PNG bytes.
    Png(Vec<u8>),
}

impl Image {
    fn data_uri(&self) -> String {
        let b64 = base64::engine::general_purpose::STANDARD;
        match self {
            Image::Svg(s) => format!("data:image/svg+xml;base64,{}", b64.encode(s.as_bytes())),
            Image::Png(p) => format!("data:image/png;base64,{}", b64.encode(p)),
        }
    }

    fn bytes(&self) -> &[u8] {
        match self {
            Image::Svg(s) => s.as_bytes(),
            Image::Png(p) => p,
        }
    }
}

/// A piece of a section.
#[derive(Clone, Debug)]
enum Block {
    Text(String),
    Pre(String),
    List(Vec<String>),
    Table { head: Vec<String>, rows: Vec<Vec<String>> },
    Figures(Vec<Figure>),
}

#[derive(Clone, Debug)]
struct Section {
    heading: String,
    blocks: Vec<Block>,
}

/// A built report.
#[derive(Clone, Debug)]
pub struct Report {
    title: String,
    sections: Vec<Section>,
}

/// A name reduced to `[a-z0-9-]`, for a file name.
fn file_safe(s: &str) -> String {
    s.to_lowercase().chars().map(|c| if c.is_ascii_alphanumeric() { c } else { '-' }).collect()
}

fn esc(s: &str) -> String {
    s.replace('&', "&amp;").replace('<', "&lt;").replace('>', "&gt;").replace('"', "&quot;")
}

fn pct(v: f64) -> String {
    format!("{:.1} %", 100.0 * v)
}

/// Builds the report of the run directory `dir`.
pub fn build_report(dir: &Path) -> Result<Report, ReportError> {
    let inputs = Inputs::find(dir)?;
    let mut sections = Vec::new();
    if let Some(d) = &inputs.demos {
        let scenes = scene_section(d)?;
        if !scenes.blocks.is_empty() {
            sections.push(scenes);
        }
    }
    if let Some(run) = &inputs.run {
        let mut blocks = vec![Block::Text(format!("{} tasks of the suite '{}':", run.tasks.len(), run.suite))];
        blocks.push(Block::List(run.tasks.clone()));
        sections.push(Section { heading: "Proposed tasks".into(), blocks });
    }
    if let Some(c) = &inputs.collect {
        sections.push(collect_section(c)?);
    }
    if let Some(t) = &inputs.train {
        sections.push(train_section(t)?);
    }
    if let Some(e) = &inputs.eval {
        sections.push(eval_section(e)?);
    }
    if let Some(run) = &inputs.run
        && run.tasks.len() >= 3
    {
        sections.push(diversity_section(run)?);
    }
    Ok(Report { title: format!("bbsea run report: {}", dir.display()), sections })
}

/// Per scene (the first recorded episode of each): the front and top cameras' renders at the
/// sensing resolution and the graph the brain read.
fn scene_section(demos: &Path) -> Result<Section, ReportError> {
    let mut firsts: BTreeMap<String, PathBuf> = BTreeMap::new();
    let mut dirs: Vec<PathBuf> = match std::fs::read_dir(demos.join("episodes")) {
        Ok(rd) => rd.filter_map(Result::ok).map(|e| e.path()).filter(|p| p.is_dir()).collect(),
        Err(_) => Vec::new(),
    };
    dirs.sort();
    let mut blocks = Vec::new();
    for d in dirs {
        let mut files: Vec<PathBuf> = std::fs::read_dir(&d)
            .map_err(io_err(&d))?
            .filter_map(Result::ok)
            .map(|e| e.path())
            .filter(|p| p.extension().is_some_and(|x| x == "mcap"))
            .collect();
        files.sort();
        let Some(f) = files.into_iter().next() else { continue };
        let s =
            crate::data::summarize(&f).map_err(|e| ReportError::Input { path: f.clone(), detail: e.to_string() })?;
        if firsts.contains_key(&s.meta.scene_name) {
            continue;
        }
        firsts.insert(s.meta.scene_name.clone(), f.clone());
        let spec: SceneSpec = serde_json::from_value(s.meta.scene.clone())
            .map_err(|e| ReportError::Input { path: f.clone(), detail: format!("its scene: {e}") })?;
        let render_err = |detail: String| ReportError::Render { scene: spec.name.clone(), detail };
        let world = reset_settled(&spec, s.meta.seed, SETTLE_S).map_err(|e| render_err(e.to_string()))?;
        let cameras = Camera::pair(320, 240);
        let (frames, _) = observe(&world.snapshot(), &cameras, world.segments());
        let mut figs = Vec::new();
        for fr in frames {
            let img = image::RgbImage::from_raw(fr.camera.width as u32, fr.camera.height as u32, fr.rgb)
                .ok_or_else(|| render_err("a frame of the wrong size".into()))?;
            let mut png = Vec::new();
            img.write_to(&mut Cursor::new(&mut png), image::ImageFormat::Png).map_err(|e| render_err(e.to_string()))?;
            figs.push(Figure {
                file: format!("scene-{}-{}.png", file_safe(&spec.name), file_safe(&fr.camera.name)),
                caption: format!("{} camera, seed {}", fr.camera.name, s.meta.seed),
                image: Image::Png(png),
            });
        }
        blocks.push(Block::Text(format!("**{}** (reset seed {}):", spec.name, s.meta.seed)));
        blocks.push(Block::Figures(figs));
        if let Some(g) = s.meta.graphs.first() {
            blocks.push(Block::Pre(g.clone()));
        }
    }
    Ok(Section { heading: "Scenes".into(), blocks })
}

fn collect_section(c: &super::inputs::CollectFile) -> Result<Section, ReportError> {
    let kinds: BTreeSet<&String> = c.tasks.iter().flat_map(|t| t.failures.keys()).collect();
    let kept: usize = c.tasks.iter().map(|t| t.successes).sum();
    let attempts: usize = c.tasks.iter().map(|t| t.attempts).sum();
    let checked: usize = c.tasks.iter().map(|t| t.truth_checked).sum();
    let agrees: usize = c.tasks.iter().map(|t| t.truth_agrees).sum();
    let mut blocks = vec![Block::Text(format!(
        "{kept} demonstrations kept of {attempts} attempts ({}) in {:.0} s.{}",
        pct(kept as f64 / attempts.max(1) as f64),
        c.wall_s,
        if checked > 0 {
            format!(
                " The judge's yes agrees with the ground truth on {agrees} of {checked} kept episodes ({}).",
                pct(agrees as f64 / checked as f64)
            )
        } else {
            " No kept episode had a ground-truth predicate to check the judge against.".into()
        }
    ))];
    let rows: Vec<String> = c.tasks.iter().map(|t| t.task.clone()).collect();
    if rows.is_empty() {
        return Ok(Section { heading: "Collection".into(), blocks });
    }
    let mut parts = vec![("kept".to_string(), c.tasks.iter().map(|t| t.successes as f64).collect::<Vec<_>>())];
    for k in &kinds {
        parts.push(((*k).clone(), c.tasks.iter().map(|t| *t.failures.get(*k).unwrap_or(&0) as f64).collect()));
    }
    let svg = plot::stacked_bars("Collection: attempts by outcome", "attempts", &rows, &parts)?;
    blocks.push(Block::Figures(vec![Figure {
        file: "collection.svg".into(),
        caption: "attempts per task: kept, and each failure kind".into(),
        image: Image::Svg(svg),
    }]));
    let mut head = vec!["task".into(), "kept / attempts".into(), "judge agrees with truth".into()];
    head.extend(kinds.iter().map(|k| (*k).clone()));
    let table_rows = c
        .tasks
        .iter()
        .map(|t| {
            let mut r = vec![
                t.task.clone(),
                format!("{}/{}", t.successes, t.attempts),
                if t.truth_checked > 0 { format!("{}/{}", t.truth_agrees, t.truth_checked) } else { "–".into() },
            ];
            r.extend(kinds.iter().map(|k| t.failures.get(*k).map(|n| n.to_string()).unwrap_or_default()));
            r
        })
        .collect();
    blocks.push(Block::Table { head, rows: table_rows });
    Ok(Section { heading: "Collection".into(), blocks })
}

fn train_section(t: &crate::policy::TrainState) -> Result<Section, ReportError> {
    let mut blocks = vec![Block::Text(t.summary())];
    let mut series = vec![(
        "training loss".to_string(),
        t.train_loss.iter().enumerate().map(|(i, v)| ((i + 1) as f64, *v)).collect::<Vec<_>>(),
    )];
    if !t.val_loss.is_empty() {
        series.push((
            "validation loss".into(),
            t.val_loss.iter().enumerate().map(|(i, v)| ((i + 1) as f64, *v)).collect(),
        ));
    }
    let mut figs = Vec::new();
    if !t.train_loss.is_empty() {
        figs.push(Figure {
            file: "training.svg".into(),
            caption: "loss per epoch".into(),
            image: Image::Svg(plot::lines("Training", "epoch", "loss", &series)?),
        });
    }
    if !t.selection.is_empty() {
        let pts = t.selection.iter().map(|(e, s)| (*e as f64, 100.0 * s)).collect();
        figs.push(Figure {
            file: "selection.svg".into(),
            caption: "rollout success of the scored epochs on validation seeds".into(),
            image: Image::Svg(plot::lines(
                "Checkpoint selection",
                "epoch",
                "success on validation seeds, %",
                &[("validation rollouts".into(), pts)],
            )?),
        });
    }
    if !figs.is_empty() {
        blocks.push(Block::Figures(figs));
    }
    Ok(Section { heading: "Training".into(), blocks })
}

fn eval_section(e: &super::inputs::EvalFile) -> Result<Section, ReportError> {
    let Some(first) = e.results.first().filter(|r| !r.tasks.is_empty()) else {
        return Ok(Section { heading: "Evaluation".into(), blocks: vec![Block::Text("No results.".into())] });
    };
    let rows: Vec<String> = first.tasks.iter().map(|t| t.task.clone()).collect();
    let mut series: Vec<(String, Vec<Option<f64>>)> = e
        .results
        .iter()
        .map(|c| {
            let vals = rows
                .iter()
                .map(|task| c.tasks.iter().find(|t| &t.task == task).map(|t| 100.0 * t.success_rate))
                .collect();
            (c.controller.clone(), vals)
        })
        .collect();
    // The published columns follow the suite's task order, which is every controller's.
    series.extend(
        e.paper.iter().map(|p| (p.name.clone(), (0..rows.len()).map(|i| p.values.get(i).copied().flatten()).collect())),
    );
    let mut blocks = vec![Block::Text(format!(
        "Suite '{}', {} episodes per task from seed {}, success by ground truth.",
        e.suite, e.episodes, e.seed_base
    ))];
    blocks.push(Block::Figures(vec![Figure {
        file: "evaluation.svg".into(),
        caption: "success per task".into(),
        image: Image::Svg(plot::grouped_bars("Evaluation", &rows, &series)?),
    }]));
    let mut head = vec!["task".to_string()];
    head.extend(series.iter().map(|(n, _)| n.clone()));
    head.push(format!("{} failures", first.controller));
    let mut table_rows: Vec<Vec<String>> =
        rows.iter()
            .enumerate()
            .map(|(i, task)| {
                let mut r = vec![task.clone()];
                r.extend(series.iter().map(|(_, v)| {
                    v.get(i).copied().flatten().map(|x| format!("{x:.1} %")).unwrap_or_else(|| "–".into())
                }));
                let mut kinds: BTreeMap<&str, usize> = BTreeMap::new();
                for ep in first.tasks[i].episodes.iter().filter(|ep| !ep.success) {
                    *kinds.entry(ep.failure.as_deref().unwrap_or("failed")).or_default() += 1;
                }
                r.push(kinds.iter().map(|(k, n)| format!("{k} {n}")).collect::<Vec<_>>().join(", "));
                r
            })
            .collect();
    let mut avg = vec!["**average**".to_string()];
    avg.extend(series.iter().map(|(_, v)| {
        let got: Vec<f64> = v.iter().flatten().copied().collect();
        if got.is_empty() { "–".into() } else { format!("**{:.1} %**", got.iter().sum::<f64>() / got.len() as f64) }
    }));
    avg.push(String::new());
    table_rows.push(avg);
    blocks.push(Block::Table { head, rows: table_rows });
    Ok(Section { heading: "Evaluation".into(), blocks })
}

fn diversity_section(run: &super::inputs::RunFile) -> Result<Section, ReportError> {
    let tasks: Vec<TaskText> = run
        .tasks
        .iter()
        .map(|t| TaskText { task: t.clone(), scene: run.suite.clone(), source: "proposed".into() })
        .collect();
    let k = (tasks.len() / 6).clamp(2, 6);
    let d = diversity(tasks, k, 0).map_err(|e| ReportError::Plot(format!("the diversity of run.json's tasks: {e}")))?;
    let svg = plot::scatter("Task diversity (MDS of TF-IDF distances)", &d.points(), &d.cluster_names)?;
    Ok(Section {
        heading: "Task diversity".into(),
        blocks: vec![
            Block::Text(format!(
                "{}: mean pairwise distance {:.3} over {} tasks; {} k-means clusters, each named by its most central task.",
                d.method,
                d.overall,
                d.tasks.len(),
                d.cluster_names.len()
            )),
            Block::Figures(vec![Figure {
                file: "diversity.svg".into(),
                caption: "tasks in the MDS plane, coloured by cluster".into(),
                image: Image::Svg(svg),
            }]),
        ],
    })
}

const STYLE: &str = "body{font-family:sans-serif;max-width:1100px;margin:2em auto;padding:0 1em;color:#222}\
h1{font-size:1.5em}h2{border-bottom:1px solid #ccc;padding-bottom:.2em;margin-top:2em}\
table{border-collapse:collapse;margin:1em 0;font-size:.9em}td,th{border:1px solid #ddd;padding:.25em .6em;text-align:left}\
th{background:#f4f4f4}pre{background:#f7f7f7;padding:.8em;overflow-x:auto;font-size:.8em}\
ol.cols{columns:3;font-size:.9em}figure{display:inline-block;margin:.5em 1em .5em 0;vertical-align:top}figcaption{font-size:.8em;color:#555}img{max-width:100%}";

/// Marks the page once every image has loaded: `data-images` on `<body>` becomes
/// "loaded/total", so a headless browser can check that none is broken.
const IMAGE_CHECK: &str = "window.addEventListener('load',function(){var i=document.images,n=0;\
for(var k=0;k<i.length;k++){if(i[k].complete&&i[k].naturalWidth>0){n++;}}\
document.body.setAttribute('data-images',n+'/'+i.length);});";

fn bold(s: &str) -> String {
    // `**x**` in cells and text becomes <b>x</b>.
    let mut out = String::new();
    for (i, part) in esc(s).split("**").enumerate() {
        if i % 2 == 1 {
            out.push_str(&format!("<b>{part}</b>"));
        } else {
            out.push_str(part);
        }
    }
    out
}

impl Report {
    /// The page: every image inline.
    pub fn to_html(&self) -> String {
        let mut s = format!(
            "<!DOCTYPE html>\n<html lang=\"en\"><head><meta charset=\"utf-8\"><title>{}</title><style>{STYLE}</style></head>\n<body>\n<h1>{}</h1>\n",
            esc(&self.title),
            esc(&self.title)
        );
        for sec in &self.sections {
            s.push_str(&format!("<h2>{}</h2>\n", esc(&sec.heading)));
            for b in &sec.blocks {
                match b {
                    Block::Text(t) => s.push_str(&format!("<p>{}</p>\n", bold(t))),
                    Block::Pre(t) => s.push_str(&format!("<pre>{}</pre>\n", esc(t))),
                    Block::List(items) => {
                        s.push_str("<ol class=\"cols\">");
                        for i in items {
                            s.push_str(&format!("<li>{}</li>", esc(i)));
                        }
                        s.push_str("</ol>\n");
                    }
                    Block::Table { head, rows } => {
                        s.push_str("<table><tr>");
                        for h in head {
                            s.push_str(&format!("<th>{}</th>", esc(h)));
                        }
                        s.push_str("</tr>\n");
                        for r in rows {
                            s.push_str("<tr>");
                            for c in r {
                                s.push_str(&format!("<td>{}</td>", bold(c)));
                            }
                            s.push_str("</tr>\n");
                        }
                        s.push_str("</table>\n");
                    }
                    Block::Figures(figs) => {
                        for f in figs {
                            s.push_str(&format!(
                                "<figure><img src=\"{}\" alt=\"{}\"><figcaption>{}</figcaption></figure>\n",
                                f.image.data_uri(),
                                esc(&f.caption),
                                esc(&f.caption)
                            ));
                        }
                    }
                }
            }
        }
        s.push_str(&format!("<script>{IMAGE_CHECK}</script>\n</body></html>\n"));
        s
    }

    /// The Markdown: images as files under `assets`.
    pub fn to_markdown(&self, assets: &str) -> String {
        let mut s = format!("# {}\n", self.title);
        for sec in &self.sections {
            s.push_str(&format!("\n## {}\n\n", sec.heading));
            for b in &sec.blocks {
                match b {
                    Block::Text(t) => s.push_str(&format!("{t}\n\n")),
                    Block::Pre(t) => s.push_str(&format!("```\n{}```\n\n", t)),
                    Block::List(items) => {
                        for (n, i) in items.iter().enumerate() {
                            s.push_str(&format!("{}. {}\n", n + 1, crate::eval::md_cell(i)));
                        }
                        s.push('\n');
                    }
                    Block::Table { head, rows } => {
                        let cell = |c: &String| crate::eval::md_cell(c);
                        s.push_str(&format!("| {} |\n", head.iter().map(cell).collect::<Vec<_>>().join(" | ")));
                        s.push_str(&format!("|{}\n", "---|".repeat(head.len())));
                        for r in rows {
                            s.push_str(&format!("| {} |\n", r.iter().map(cell).collect::<Vec<_>>().join(" | ")));
                        }
                        s.push('\n');
                    }
                    Block::Figures(figs) => {
                        for f in figs {
                            s.push_str(&format!("![{}]({assets}/{})\n", f.caption, f.file));
                        }
                        s.push('\n');
                    }
                }
            }
        }
        s
    }

    /// Every figure of the report.
    pub fn figures(&self) -> impl Iterator<Item = &Figure> {
        self.sections.iter().flat_map(|s| &s.blocks).flat_map(|b| match b {
            Block::Figures(f) => f.as_slice(),
            _ => &[],
        })
    }

    /// Writes `report.html`, `report.md` and the Markdown's pictures in `report/` into `dir`;
    /// returns the page's path.
    pub fn write(&self, dir: &Path) -> Result<PathBuf, ReportError> {
        let assets = dir.join("report");
        std::fs::create_dir_all(&assets).map_err(io_err(&assets))?;
        for f in self.figures() {
            let p = assets.join(&f.file);
            std::fs::write(&p, f.image.bytes()).map_err(io_err(&p))?;
        }
        let md = dir.join("report.md");
        std::fs::write(&md, self.to_markdown("report")).map_err(io_err(&md))?;
        let html = dir.join("report.html");
        std::fs::write(&html, self.to_html()).map_err(io_err(&html))?;
        Ok(html)
    }
}
