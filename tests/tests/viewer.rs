//! The HTML replay viewer in headless Chromium (Debian's `chromium`): the
//! demo's replay loads without errors and a screenshot at a given time
//! shows the robots. Skipped when Chromium is missing, unless
//! `GANTRY_REQUIRE_BROWSER=1` (CI installs it).

use std::path::{Path, PathBuf};
use std::process::Command;

use gantry_tests::{gantry, repo_root, scratch_dir};

/// Chromium's path, or `None` (skipping) when it is not installed.
fn chromium() -> Option<PathBuf> {
    let found = ["/usr/bin/chromium", "/usr/bin/chromium-browser"]
        .into_iter()
        .map(PathBuf::from)
        .find(|p| p.exists());
    if found.is_none() {
        assert!(
            std::env::var_os("GANTRY_REQUIRE_BROWSER").is_none(),
            "GANTRY_REQUIRE_BROWSER is set but Chromium is not installed (apt-get install chromium)"
        );
        eprintln!("skipped: Chromium is not installed");
    }
    found
}

/// Runs headless Chromium on `url` with `extra` arguments; returns stdout
/// and stderr.
fn headless(browser: &Path, profile: &Path, url: &str, extra: &[&str]) -> (String, String) {
    let output = Command::new(browser)
        .args([
            "--headless",
            "--no-sandbox",
            "--disable-gpu",
            "--enable-unsafe-swiftshader",
            "--disable-quic",
            "--no-first-run",
            "--disable-background-networking",
            "--disable-component-update",
            "--disable-sync",
            "--enable-logging=stderr",
            "--virtual-time-budget=5000",
            "--window-size=1000,700",
        ])
        .arg(format!("--user-data-dir={}", profile.display()))
        .args(extra)
        .arg(url)
        .output()
        .expect("Chromium starts");
    (
        String::from_utf8_lossy(&output.stdout).into_owned(),
        String::from_utf8_lossy(&output.stderr).into_owned(),
    )
}

/// A screenshot of `url` into `shot`, decoded: its pixels and their layout.
fn screenshot(
    browser: &Path,
    profile: &Path,
    url: &str,
    shot: &Path,
) -> (Vec<u8>, png::OutputInfo) {
    let (_, log) = headless(
        browser,
        profile,
        url,
        &[&format!("--screenshot={}", shot.display())],
    );
    let decoder =
        png::Decoder::new(std::fs::File::open(shot).unwrap_or_else(|e| panic!("{e}\n{log}")));
    let mut reader = decoder.read_info().unwrap();
    let mut pixels = vec![0; reader.output_buffer_size()];
    let info = reader.next_frame(&mut pixels).unwrap();
    (pixels, info)
}

#[test]
fn the_demo_replay_opens_in_chromium_and_shows_the_robots() {
    let Some(browser) = chromium() else { return };
    let dir = scratch_dir("viewer-demo");
    let html = dir.join("demo.html");
    let scene = repo_root().join("scenes/demo.toml");
    let run = gantry(&[
        "-q",
        "run",
        scene.to_str().unwrap(),
        "--duration",
        "4",
        "--html",
        html.to_str().unwrap(),
    ]);
    assert_eq!(run.code, 0, "{}", run.stderr);
    let page = std::fs::read_to_string(&html).unwrap();
    // Self-contained: nothing fetched from anywhere.
    for remote in ["http://", "https://", "<script src", "<link "] {
        assert!(!page.contains(remote), "the page refers to {remote}");
    }
    let url = format!("file://{}#t=3", html.display());
    let profile = dir.join("profile");
    let (dom, log) = headless(&browser, &profile, &url, &["--dump-dom"]);
    assert!(
        dom.contains(r#"data-state="ready""#),
        "not ready:\n{}\n{log}",
        &dom[..dom.len().min(400)]
    );
    assert!(!log.contains("Uncaught"), "console errors:\n{log}");

    let shot = dir.join("shot.png");
    let (pixels, info) = screenshot(&browser, &profile, &url, &shot);
    let channels = info.color_type.samples();
    assert!(
        info.width >= 900 && info.height >= 600,
        "{}x{}",
        info.width,
        info.height
    );
    // The four arms are drawn in orange, blue, green and pink (lit, so
    // brightness varies): count pixels of each hue.
    let mut counts = [0usize; 4];
    for p in pixels[..info.buffer_size()].chunks(channels) {
        let (r, g, b) = (f32::from(p[0]), f32::from(p[1]), f32::from(p[2]));
        let hue = [
            r > 1.4 * g && g > 1.4 * b && r > 90.0,  // orange
            b > 1.3 * r && b > 1.15 * g && b > 90.0, // blue
            g > 1.4 * r && g > 1.3 * b && g > 90.0,  // green
            r > 1.3 * g && b > 1.3 * g && r > 90.0,  // pink
        ];
        for (count, is) in counts.iter_mut().zip(hue) {
            *count += usize::from(is);
        }
    }
    eprintln!("robot-coloured pixels (orange, blue, green, pink): {counts:?}");
    for (count, colour) in counts.iter().zip(["orange", "blue", "green", "pink"]) {
        assert!(
            *count > 300,
            "{colour}: {count} pixels; counts {counts:?} ({})",
            shot.display()
        );
    }
}

/// A run that fails its checks: the viewer draws the links in collision
/// red and names the first failure beside the time slider.
#[test]
fn the_replay_of_a_failed_run_shows_the_collision_in_red_and_the_first_failure() {
    let dir = scratch_dir("viewer-failure");
    let html = dir.join("touching.html");
    let scene = repo_root().join("tests/scenes/arms-touching.toml");
    let run = gantry(&[
        "-q",
        "run",
        scene.to_str().unwrap(),
        "--duration",
        "1",
        "--html",
        html.to_str().unwrap(),
    ]);
    assert_eq!(run.code, 3, "{}", run.stderr);
    let page = std::fs::read_to_string(&html).unwrap();
    assert!(
        page.contains(r#""first_failure":{"frame":0,"text":"t = 0.000 s: `arm_west/hand` touches `arm_east/hand`"#),
        "the first failure is embedded"
    );
    let Some(browser) = chromium() else { return };
    let url = format!("file://{}#t=0", html.display());
    let profile = dir.join("profile");
    let (dom, log) = headless(&browser, &profile, &url, &["--dump-dom"]);
    assert!(dom.contains(r#"data-state="ready""#), "not ready: {log}");
    assert!(dom.contains("first failure: t = 0.000 s"), "{log}");
    let shot = dir.join("shot.png");
    let (pixels, info) = screenshot(&browser, &profile, &url, &shot);
    let channels = info.color_type.samples();
    let red = pixels[..info.buffer_size()]
        .chunks(channels)
        .filter(|p| {
            p[0] > 150
                && u16::from(p[1]) * 3 < u16::from(p[0])
                && u16::from(p[2]) * 3 < u16::from(p[0])
        })
        .count();
    assert!(red > 1000, "{red} red pixels ({})", shot.display());
}

/// A sensor-based run: the replay draws the robot's occupancy map as
/// voxels and its camera's frustum.
#[test]
fn the_replay_of_a_sensor_based_run_shows_the_map_as_voxels_and_the_camera_frustum() {
    let dir = scratch_dir("viewer-map");
    let html = dir.join("room.html");
    let scene = repo_root().join("scenes/humanoid-unknown-room.toml");
    // 4.05 s: the map is drawn at 0, 2 and 4 s.
    let run = gantry(&[
        "-q",
        "run",
        scene.to_str().unwrap(),
        "--duration",
        "4.05",
        "--no-verify",
        "--html",
        html.to_str().unwrap(),
    ]);
    assert_eq!(run.code, 0, "{}", run.stderr);
    let page = std::fs::read_to_string(&html).unwrap();
    assert!(
        page.contains(r#""voxel_size":0.04"#),
        "the map is embedded as voxels"
    );
    let Some(browser) = chromium() else { return };
    let url = format!("file://{}#t=4", html.display());
    let profile = dir.join("profile");
    let (dom, log) = headless(&browser, &profile, &url, &["--dump-dom"]);
    assert!(dom.contains(r#"data-state="ready""#), "not ready: {log}");
    assert!(!log.contains("Uncaught"), "console errors:\n{log}");
    let shot = dir.join("shot.png");
    let (pixels, info) = screenshot(&browser, &profile, &url, &shot);
    let channels = info.color_type.samples();
    // Overlays are drawn unlit, in their own colours: the map's voxels
    // (0.85, 0.45, 0.2) and the frustum (0.6, 0.6, 0.95).
    let count = |rgb: [f32; 3]| {
        pixels[..info.buffer_size()]
            .chunks(channels)
            .filter(|p| (0..3).all(|c| (f32::from(p[c]) - rgb[c] * 255.0).abs() < 8.0))
            .count()
    };
    let (voxels, frustum) = (count([0.85, 0.45, 0.2]), count([0.6, 0.6, 0.95]));
    eprintln!("map pixels {voxels}, frustum pixels {frustum}");
    assert!(voxels > 200, "{voxels} map pixels ({})", shot.display());
    assert!(
        frustum > 50,
        "{frustum} frustum pixels ({})",
        shot.display()
    );
}
