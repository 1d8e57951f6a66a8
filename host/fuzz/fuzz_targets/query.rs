//! Any line given to `gantry query` on the demo scene: an answer or an
//! error, never a panic.
#![no_main]

use std::path::Path;
use std::sync::Mutex;
use std::sync::OnceLock;

use gantry_host::cli::query::QuerySession;
use gantry_host::scene::load_scene;
use libfuzzer_sys::fuzz_target;

fn session() -> &'static Mutex<QuerySession> {
    static SESSION: OnceLock<Mutex<QuerySession>> = OnceLock::new();
    SESSION.get_or_init(|| {
        let scene =
            load_scene(&Path::new(env!("CARGO_MANIFEST_DIR")).join("../../scenes/demo.toml"))
                .expect("the demo scene loads");
        Mutex::new(QuerySession::new(scene))
    })
}

fuzz_target!(|data: &[u8]| {
    if let Ok(text) = std::str::from_utf8(data) {
        let mut session = session().lock().unwrap_or_else(|e| e.into_inner());
        for (number, line) in text.lines().enumerate() {
            let _ = session.answer_line(line, number + 1);
        }
    }
});
