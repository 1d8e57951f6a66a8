//! A scene file, its robot's URDF and a mesh that URDF uses, all from the
//! fuzzer's bytes (split at 0xFF): loading them and building their
//! collision world gives a scene or an error naming the file, never a
//! panic.
#![no_main]

use gantry_host::collision::{CollisionWorld, MeshCache};
use gantry_host::scene::{PackagePath, parse_scene_with};
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let mut parts = data.splitn(3, |&b| b == 0xFF);
    let (scene, urdf, mesh) = (parts.next(), parts.next(), parts.next());
    let Some(Ok(scene)) = scene.map(std::str::from_utf8) else {
        return;
    };
    let dir = std::env::temp_dir().join(format!("gantry-fuzz-scene-{}", std::process::id()));
    std::fs::create_dir_all(&dir).expect("a scratch folder");
    std::fs::write(dir.join("robot.urdf"), urdf.unwrap_or_default()).expect("scratch file");
    std::fs::write(dir.join("part.stl"), mesh.unwrap_or_default()).expect("scratch file");
    let file = dir.join("scene.toml");
    if let Ok(scene) = parse_scene_with(&file, scene, &PackagePath::new(&[])) {
        let _ = CollisionWorld::from_scene(&scene, &mut MeshCache::default());
    }
});
