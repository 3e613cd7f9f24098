//! `bbsea render`: a PNG per camera and channel (RGB, colour-mapped depth, segmentation).

use std::path::PathBuf;
use std::process::ExitCode;

use anyhow::Context;
use clap::Args;

use crate::sense::Frame;

/// Arguments of `bbsea render`.
#[derive(Debug, Args)]
pub struct RenderArgs {
    #[command(flatten)]
    sense: super::sensing::SenseArgs,
    /// Where the PNGs go (created if missing).
    #[arg(long, default_value = "out/render")]
    out: PathBuf,
}

/// Renders both cameras and writes `<camera>_{rgb,depth,seg}.png`.
pub fn run(a: &RenderArgs) -> anyhow::Result<ExitCode> {
    let (_, frames, _) = super::sensing::sense(&a.sense)?;
    std::fs::create_dir_all(&a.out).with_context(|| format!("creating {}", a.out.display()))?;
    for f in &frames {
        for (channel, img) in [("rgb", f.rgb.clone()), ("depth", depth_colours(f)), ("seg", segment_colours(f))] {
            let path = a.out.join(format!("{}_{channel}.png", f.camera.name));
            image::save_buffer(
                &path,
                &img,
                f.camera.width as u32,
                f.camera.height as u32,
                image::ExtendedColorType::Rgb8,
            )
            .with_context(|| format!("writing {}", path.display()))?;
            outln!("{}", path.display());
        }
    }
    Ok(ExitCode::SUCCESS)
}

/// Depth as colour: near warm, far cool, nothing black; scaled to the frame's own range.
fn depth_colours(f: &Frame) -> Vec<u8> {
    let hit = f.depth.iter().copied().filter(|d| *d > 0.0);
    let (lo, hi) = hit.fold((f32::INFINITY, 0.0f32), |(lo, hi), d| (lo.min(d), hi.max(d)));
    let span = (hi - lo).max(1e-6);
    f.depth
        .iter()
        .flat_map(|&d| {
            if d <= 0.0 {
                return [0, 0, 0];
            }
            let t = ((d - lo) / span).clamp(0.0, 1.0);
            let r = (255.0 * (1.0 - t).powf(0.8)) as u8;
            let g = (255.0 * (1.0 - (2.0 * t - 1.0).abs())) as u8;
            let b = (255.0 * t.powf(0.8)) as u8;
            [r, g, b]
        })
        .collect()
}

/// Segmentation as colour: a fixed, well-spread colour per id, background black.
fn segment_colours(f: &Frame) -> Vec<u8> {
    f.segmentation
        .iter()
        .flat_map(|&id| {
            if id == 0 {
                return [0, 0, 0];
            }
            let h = (id as u32).wrapping_mul(2_654_435_761);
            [(h >> 24) as u8 | 0x40, (h >> 16) as u8 | 0x40, (h >> 8) as u8 | 0x40]
        })
        .collect()
}
