//! `gantry plot RECORD --out DIR`: SVG figures of a run's record.

use std::path::PathBuf;

use anyhow::Context;
use clap::Args;

use super::PackageDirs;
use crate::collision::MeshCache;
use crate::record::Record;
use crate::record::plots::write_plots;
use crate::scene::load_scene_with;

/// Arguments of `gantry plot`.
#[derive(Debug, Args)]
pub struct PlotArgs {
    /// The record written by `gantry run --record`.
    record: PathBuf,
    /// The folder to write the figures (and an index.html) into.
    #[arg(long, value_name = "DIR")]
    out: PathBuf,
    /// The scene the record was made from (default: the one it names).
    #[arg(long, value_name = "SCENE")]
    scene: Option<PathBuf>,
    #[command(flatten)]
    packages: PackageDirs,
}

/// Writes the figures and lists them.
pub fn plot(args: &PlotArgs) -> anyhow::Result<i32> {
    let record = Record::read(&args.record)?;
    let scene_file = &args
        .scene
        .clone()
        .unwrap_or_else(|| crate::record::recording::scene_of(&record.header.scene, &args.record));
    let scene = load_scene_with(scene_file, &args.packages.search_path())
        .with_context(|| format!("the record's scene {}", scene_file.display()))?;
    let files = write_plots(&record, &scene, &args.out, &mut MeshCache::default())
        .map_err(anyhow::Error::msg)?;
    for file in &files {
        println!("{}", file.display());
    }
    Ok(0)
}
