//! `gantry new-plugin NAME`: a new plugin crate, copied from the example
//! plugin (`plugins/sine`), that builds on its own with `cargo build --release`.

use std::path::{Path, PathBuf};

use anyhow::{Context, bail};
use clap::Args;

/// The example plugin's source: the template.
const TEMPLATE: &str = include_str!("../../../plugins/sine/src/lib.rs");

/// Arguments of `gantry new-plugin`.
#[derive(Debug, Args)]
pub struct NewPluginArgs {
    /// The plugin's name (letters, digits, `_` and `-`; starts with a letter).
    name: String,
    /// The folder to create the crate in (default: the current folder).
    #[arg(long, default_value = ".")]
    dir: PathBuf,
    /// The gantry-plugin-api source folder to depend on (default: the one
    /// this `gantry` was built from, or the published version if it is gone).
    #[arg(long, value_name = "DIR")]
    api_path: Option<PathBuf>,
}

/// `my-planner` → `MyPlanner`.
fn camel_case(name: &str) -> String {
    name.split(['-', '_'])
        .filter(|part| !part.is_empty())
        .map(|part| {
            let mut chars = part.chars();
            chars
                .next()
                .map(|c| c.to_ascii_uppercase().to_string() + chars.as_str())
                .unwrap_or_default()
        })
        .collect()
}

/// The template's source with the plugin's name and type renamed.
fn plugin_source(name: &str) -> anyhow::Result<String> {
    let marker = "const PLUGIN_NAME: &str = \"sine\";";
    if !TEMPLATE.contains(marker) || !TEMPLATE.contains("SinePlugin") {
        bail!("the example plugin no longer has the markers the scaffold renames");
    }
    Ok(TEMPLATE
        .replace(marker, &format!("const PLUGIN_NAME: &str = \"{name}\";"))
        // SinePlugin, SineSettings, SineReport.
        .replace("Sine", &camel_case(name)))
}

/// The dependency line for gantry-plugin-api.
fn api_dependency(api_path: Option<&Path>) -> anyhow::Result<String> {
    let built_from = Path::new(env!("CARGO_MANIFEST_DIR")).join("../plugin-api");
    let path = match api_path {
        Some(p) => Some(
            p.canonicalize()
                .with_context(|| format!("--api-path {} does not exist", p.display()))?,
        ),
        None => built_from.canonicalize().ok(),
    };
    Ok(match path {
        Some(p) => format!(
            "gantry-plugin-api = {{ path = {:?} }}",
            p.display().to_string()
        ),
        None => format!("gantry-plugin-api = \"{}\"", gantry_plugin_api::API_VERSION),
    })
}

/// A one-robot scene driven by the new plugin, using Gantry's example arm
/// (by absolute path, when this `gantry` was built from a source tree).
fn example_scene(name: &str) -> String {
    let arm = Path::new(env!("CARGO_MANIFEST_DIR")).join("../scenes/robots/planar3.urdf");
    let urdf = match arm.canonicalize() {
        Ok(path) => path.display().to_string(),
        Err(_) => "path/to/your/robot.urdf".to_owned(),
    };
    format!(
        "# A scene for the `{name}` plugin: `gantry run scene.toml --plugin-dir target/release`.\n\n\
         [simulation]\ndt = 0.01\nduration = 2.0\n\n\
         [[robot]]\nname = \"arm\"\nurdf = {urdf:?}\n\n\
         [[controller]]\nname = \"{name}\"\nplugin = \"{name}\"\nrobots = [\"arm\"]\n"
    )
}

/// Writes the new crate and says how to build and load it.
pub fn scaffold(args: &NewPluginArgs) -> anyhow::Result<()> {
    let name = &args.name;
    let valid = name.chars().next().is_some_and(|c| c.is_ascii_alphabetic())
        && name
            .chars()
            .all(|c| c.is_ascii_alphanumeric() || c == '_' || c == '-');
    if !valid {
        bail!(
            "plugin name `{name}` must start with a letter and hold only letters, digits, `_` and `-`"
        );
    }
    let root = args.dir.join(name);
    if root.exists() {
        bail!(
            "{} already exists; choose another name or --dir",
            root.display()
        );
    }
    std::fs::create_dir_all(root.join("src"))
        .with_context(|| format!("cannot create {}", root.display()))?;
    let manifest = format!(
        "[package]\nname = \"{name}\"\nversion = \"0.1.0\"\nedition = \"2024\"\npublish = false\n\n\
         [lib]\ncrate-type = [\"cdylib\"]\n\n[dependencies]\n{}\nserde = {{ version = \"1\", features = [\"derive\"] }}\n\n\
         # A crate of its own, not a member of any enclosing workspace.\n[workspace]\n",
        api_dependency(args.api_path.as_deref())?
    );
    let library = format!(
        "{}{}{}",
        std::env::consts::DLL_PREFIX,
        name.replace('-', "_"),
        std::env::consts::DLL_SUFFIX
    );
    let readme = format!(
        "# {name}\n\nA Gantry plugin. Build it, then point `gantry` at the folder holding the library:\n\n\
         ```sh\ncargo build --release\ngantry plugins --plugin-dir target/release\n\
         gantry run scene.toml --plugin-dir target/release\n```\n\n\
         The library is `target/release/{library}`. In a scene, a controller uses it with\n\
         `plugin = \"{name}\"`; `scene.toml` is one such scene.\n"
    );
    let write = |file: &str, text: &str| {
        std::fs::write(root.join(file), text)
            .with_context(|| format!("cannot write {}", root.join(file).display()))
    };
    write("Cargo.toml", &manifest)?;
    write("src/lib.rs", &plugin_source(name)?)?;
    write("README.md", &readme)?;
    write("scene.toml", &example_scene(name))?;
    println!("created plugin crate {}", root.display());
    println!("build it:  cd {} && cargo build --release", root.display());
    println!(
        "run it:    gantry run {} --plugin-dir {}",
        root.join("scene.toml").display(),
        root.join("target/release").display()
    );
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn renames_the_plugin_and_its_type() {
        let source = plugin_source("my-planner").unwrap();
        assert!(source.contains("const PLUGIN_NAME: &str = \"my-planner\";"));
        assert!(source.contains("export_plugin!(MyPlannerPlugin);"));
        assert!(!source.contains("SinePlugin"));
    }
}
