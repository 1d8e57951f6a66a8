//! Plugin discovery and loading: good libraries load, and a garbage file,
//! an empty file and a real library that is no plugin are each reported
//! with a readable reason while the others still load and run.

use std::path::{Path, PathBuf};
use std::process::Command;

use gantry_tests::{gantry, library_file_name, repo_root, scratch_dir, workspace_plugin};

/// Rust's own `libstd` shared library: a real, loadable library that is not
/// a Gantry plugin.
fn a_non_plugin_library() -> PathBuf {
    let output = Command::new("rustc")
        .args(["--print", "target-libdir"])
        .output()
        .expect("rustc runs");
    let dir = PathBuf::from(String::from_utf8(output.stdout).unwrap().trim());
    std::fs::read_dir(&dir)
        .unwrap()
        .filter_map(Result::ok)
        .map(|e| e.path())
        .find(|p| {
            let name = p.file_name().unwrap().to_string_lossy();
            name.starts_with(std::env::consts::DLL_PREFIX)
                && name.contains("std-")
                && name.ends_with(std::env::consts::DLL_SUFFIX)
        })
        .unwrap_or_else(|| panic!("no libstd shared library in {}", dir.display()))
}

fn bad_plugin_dir(label: &str) -> PathBuf {
    let dir = scratch_dir(&format!("loading-bad-{label}"));
    std::fs::write(
        dir.join(library_file_name("garbage")),
        b"\x7fELF but not really, just bytes",
    )
    .unwrap();
    std::fs::write(dir.join(library_file_name("empty")), b"").unwrap();
    std::fs::copy(
        a_non_plugin_library(),
        dir.join(library_file_name("not_a_plugin")),
    )
    .unwrap();
    // A real plugin cut short (an interrupted copy): dlopen would map it
    // and die of SIGBUS at the first page past its end.
    let whole = std::fs::read(workspace_plugin("gantry-plugin-sine")).unwrap();
    std::fs::write(
        dir.join(library_file_name("truncated")),
        &whole[..whole.len() / 3],
    )
    .unwrap();
    std::fs::write(dir.join("README.txt"), "not a library name: ignored").unwrap();
    dir
}

fn entry<'a>(list: &'a [serde_json::Value], path_end: &str) -> &'a serde_json::Value {
    list.iter()
        .find(|e| e["path"].as_str().is_some_and(|p| p.ends_with(path_end)))
        .unwrap_or_else(|| panic!("no entry for {path_end} in {list:#?}"))
}

#[test]
fn plugins_lists_every_library_with_its_status() {
    let dir = bad_plugin_dir("list");
    let run = gantry(&["plugins", "--json", "--plugin-dir", dir.to_str().unwrap()]);
    assert_eq!(run.code, 0, "{}", run.stderr);
    let list: Vec<serde_json::Value> = serde_json::from_str(&run.stdout).expect("JSON array");
    for (crate_name, plugin) in [
        ("gantry-plugin-sine", "sine"),
        ("gantry-fixture-probe", "probe"),
    ] {
        let path = workspace_plugin(crate_name);
        let e = entry(&list, &path.file_name().unwrap().to_string_lossy());
        assert_eq!(e["name"], plugin);
        assert_eq!(e["status"], "loaded");
        assert_eq!(e["api_version"], gantry_plugin_api::API_VERSION);
        assert_eq!(e["version"], "0.1.0");
        assert!(Path::new(e["path"].as_str().unwrap()).is_absolute());
    }
    for (file, reason) in [
        ("garbage", "is corrupt"),
        ("empty", "cannot be opened as a dynamic library"),
        ("truncated", "is truncated or corrupt"),
        ("not_a_plugin", "is not a Gantry plugin"),
    ] {
        let e = entry(&list, &library_file_name(file));
        assert_eq!(e["status"], "error");
        assert_eq!(e["name"], e["path"], "a non-plugin is named by its path");
        let error = e["error"].as_str().unwrap();
        assert!(error.contains(reason), "{file}: {error}");
        assert!(
            error.lines().count() <= 2 && error.len() < 600,
            "{file}: one short paragraph: {error}"
        );
    }
    assert!(!run.stdout.contains("README.txt"));
}

#[test]
fn bad_libraries_do_not_stop_a_run() {
    let dir = bad_plugin_dir("run");
    let demo = repo_root().join("scenes/demo.toml");
    let run = gantry(&[
        "run",
        demo.to_str().unwrap(),
        "--plugin-dir",
        dir.to_str().unwrap(),
    ]);
    assert_eq!(run.code, 0, "{}\n{}", run.stdout, run.stderr);
    assert!(run.stdout.contains("outcome: success"));
    for reason in ["is not a Gantry plugin", "is truncated or corrupt"] {
        assert!(
            run.stderr.contains(reason),
            "load failures are reported: {}",
            run.stderr
        );
    }
}

#[test]
fn plugin_dirs_come_from_the_environment_too() {
    let dir = scratch_dir("loading-env");
    std::fs::write(dir.join(library_file_name("junk")), b"junk").unwrap();
    let output = Command::new(gantry_tests::gantry_exe())
        .args(["plugins", "--json"])
        .env("GANTRY_PLUGIN_PATH", &dir)
        .output()
        .unwrap();
    let list: Vec<serde_json::Value> = serde_json::from_slice(&output.stdout).unwrap();
    assert_eq!(entry(&list, &library_file_name("junk"))["status"], "error");
}

#[test]
fn a_scene_naming_a_missing_plugin_is_bad_input() {
    let dir = scratch_dir("loading-missing");
    let scene = gantry_tests::write_scene(
        &dir,
        "missing.toml",
        "[[robot]]\nname = \"r\"\nurdf = \"@ROBOTS@/planar3.urdf\"\n\n[[controller]]\nname = \"c\"\nplugin = \"nonesuch\"\nrobots = [\"r\"]\n",
    );
    let run = gantry(&["run", scene.to_str().unwrap()]);
    assert_eq!(run.code, 2);
    assert!(
        run.stderr
            .contains("missing.toml:6:8: controller `c` uses plugin `nonesuch`"),
        "{}",
        run.stderr
    );
    // The loaded plugins are listed.
    let listed = run.stderr.split("loaded plugins (").nth(1).unwrap_or("");
    let listed: Vec<&str> = listed.split(')').next().unwrap_or("").split(", ").collect();
    assert!(
        listed.contains(&"probe") && listed.contains(&"sine"),
        "{}",
        run.stderr
    );
}
