//! `gantry replay RECORD`: read a run's record back (all of it, or up to
//! the last step a killed run wrote) and turn it into other forms.

use std::path::PathBuf;

use anyhow::Context;
use clap::Args;

use super::PackageDirs;
use crate::record::Record;
use crate::scene::load_scene_with;

/// Arguments of `gantry replay`.
#[derive(Debug, Args)]
pub struct ReplayArgs {
    /// The record written by `gantry run --record`.
    record: PathBuf,
    /// Write the record as one JSON document of columns (a time array, per
    /// robot its joint names and one series per joint).
    #[arg(long, value_name = "FILE.json")]
    json: Option<PathBuf>,
    /// Write the 3D replay viewer: one self-contained HTML file.
    #[arg(long, value_name = "FILE.html")]
    html: Option<PathBuf>,
    /// The scene the record was made from (default: the one it names).
    #[arg(long, value_name = "SCENE")]
    scene: Option<PathBuf>,
    #[command(flatten)]
    packages: PackageDirs,
}

/// Reads the record, prints what it holds and writes the asked-for forms.
pub fn replay(args: &ReplayArgs) -> anyhow::Result<i32> {
    let record = Record::read(&args.record)?;
    let (first, last) = match (record.samples.first(), record.samples.last()) {
        (Some(a), Some(b)) => (a.t, b.t),
        _ => (0.0, 0.0),
    };
    println!(
        "{}: {} samples from t = {first:.3} s to {last:.3} s of {} ({} robots, {} objects){}",
        args.record.display(),
        record.samples.len(),
        record.header.scene.display(),
        record.header.robots.len(),
        record.header.objects.len(),
        if record.truncated {
            "; the last line was cut off (the run was killed) and is left out"
        } else {
            ""
        }
    );
    if let Some(file) = &args.json {
        let text = serde_json::to_string(&record.columns())?;
        std::fs::write(file, text + "\n")
            .with_context(|| format!("cannot write {}", file.display()))?;
        println!("columns written to {}", file.display());
    }
    if let Some(file) = &args.html {
        let scene_file = &args.scene.clone().unwrap_or_else(|| {
            crate::record::recording::scene_of(&record.header.scene, &args.record)
        });
        let scene = load_scene_with(scene_file, &args.packages.search_path())
            .with_context(|| format!("the record's scene {}", scene_file.display()))?;
        crate::record::viewer::write_html(&record, &scene, file, &Default::default())
            .map_err(anyhow::Error::msg)?;
        println!(
            "viewer written to {} (open it in a browser)",
            file.display()
        );
    }
    Ok(0)
}
