//! The host's modules form layers, bottom to top (the README's
//! "Architecture" section draws them); a module may use the ones below it
//! and never one above it or beside it. This test reads every `crate::…`
//! path in `host/src` and fails on one that runs upward or sideways, so the
//! order stays true as the code grows.

use std::path::{Path, PathBuf};

/// The layers, bottom first; modules on one line share a layer and must
/// not use each other.
const LAYERS: &[&[&str]] = &[
    &["rng"],
    &["scene"],
    &["kinematics"],
    &["collision"],
    &["physics", "planning", "sensors"],
    &["world"],
    &["verify", "plugins"],
    &["sim"],
    &["record"],
    &["cli"],
];

fn layer(module: &str) -> Option<usize> {
    LAYERS.iter().position(|layer| layer.contains(&module))
}

fn rust_files(dir: &Path, out: &mut Vec<PathBuf>) {
    for entry in std::fs::read_dir(dir).expect("host/src is readable") {
        let path = entry.expect("a directory entry").path();
        if path.is_dir() {
            rust_files(&path, out);
        } else if path.extension().is_some_and(|e| e == "rs") {
            out.push(path);
        }
    }
}

/// The top-level modules a file names through `crate::`, with the line.
fn crate_uses(text: &str) -> Vec<(usize, String)> {
    let mut found = Vec::new();
    for (number, line) in text.lines().enumerate() {
        let code = line.split("//").next().unwrap_or("");
        let mut rest = code;
        while let Some(at) = rest.find("crate::") {
            let after = &rest[at + "crate::".len()..];
            let name: String = after
                .chars()
                .take_while(|c| c.is_alphanumeric() || *c == '_')
                .collect();
            // `crate::{a, b}` groups: every name in the braces.
            if name.is_empty() && after.starts_with('{') {
                let group = after[1..].split('}').next().unwrap_or("");
                for item in group.split(',') {
                    let item: String = item
                        .trim()
                        .chars()
                        .take_while(|c| c.is_alphanumeric() || *c == '_')
                        .collect();
                    if !item.is_empty() {
                        found.push((number + 1, item));
                    }
                }
            } else if !name.is_empty() {
                found.push((number + 1, name));
            }
            rest = after;
        }
    }
    found
}

#[test]
fn no_module_of_the_host_uses_one_above_or_beside_it() {
    let src = Path::new(env!("CARGO_MANIFEST_DIR")).join("src");
    let mut files = Vec::new();
    rust_files(&src, &mut files);
    let mut wrong = Vec::new();
    let mut checked = 0;
    for file in &files {
        let relative = file.strip_prefix(&src).expect("under src");
        let first = relative.components().next().expect("a path");
        let module = first.as_os_str().to_string_lossy();
        let module = module.trim_end_matches(".rs");
        if matches!(module, "lib" | "main") {
            continue;
        }
        let own = layer(module)
            .unwrap_or_else(|| panic!("module `{module}` is in no layer of this test: add it"));
        let text = std::fs::read_to_string(file).expect("a source file");
        for (line, used) in crate_uses(&text) {
            checked += 1;
            let Some(theirs) = layer(&used) else {
                wrong.push(format!(
                    "{}:{line}: `crate::{used}` is in no layer",
                    relative.display()
                ));
                continue;
            };
            if theirs > own || (theirs == own && used != module) {
                wrong.push(format!(
                    "{}:{line}: `{module}` uses `crate::{used}`, which is {}",
                    relative.display(),
                    if theirs > own {
                        "above it"
                    } else {
                        "beside it"
                    }
                ));
            }
        }
    }
    assert!(checked > 100, "only {checked} `crate::` paths found");
    assert!(
        wrong.is_empty(),
        "imports against the layers:\n{}",
        wrong.join("\n")
    );
}

#[test]
fn the_layer_test_sees_grouped_and_inline_paths() {
    let uses = crate_uses(
        "use crate::{scene::Scene, world};\nlet x = crate::kinematics::Workspace::new(m); // crate::cli\n",
    );
    let names: Vec<&str> = uses.iter().map(|(_, n)| n.as_str()).collect();
    assert_eq!(names, ["scene", "world", "kinematics"]);
}

#[test]
fn the_stable_abi_does_not_use_the_sdk() {
    let abi = Path::new(env!("CARGO_MANIFEST_DIR")).join("../plugin-api/src/abi.rs");
    let text = std::fs::read_to_string(abi).expect("abi.rs");
    let uses = crate_uses(&text);
    assert!(
        uses.iter().all(|(_, m)| m != "sdk"),
        "abi.rs uses the SDK: {uses:?}"
    );
}
