//! Any bytes as a record file: reading it, and drawing the replay viewer
//! of what reads against the demo scene, gives a record or an error naming
//! the line, never a panic.
#![no_main]

use std::path::Path;
use std::sync::OnceLock;

use gantry_host::collision::MeshCache;
use gantry_host::record::{Record, viewer};
use gantry_host::scene::{Scene, load_scene};
use libfuzzer_sys::fuzz_target;

fn demo() -> &'static Scene {
    static DEMO: OnceLock<Scene> = OnceLock::new();
    DEMO.get_or_init(|| {
        load_scene(&Path::new(env!("CARGO_MANIFEST_DIR")).join("../../scenes/demo.toml"))
            .expect("the demo scene loads")
    })
}

fuzz_target!(|data: &[u8]| {
    let dir = std::env::temp_dir().join(format!("gantry-fuzz-record-{}", std::process::id()));
    std::fs::create_dir_all(&dir).expect("a scratch folder");
    let file = dir.join("run.rec");
    std::fs::write(&file, data).expect("scratch file");
    if let Ok(record) = Record::read(&file) {
        let _ = viewer::write_html(
            &record,
            demo(),
            &dir.join("run.html"),
            &MeshCache::default(),
        );
    }
});
