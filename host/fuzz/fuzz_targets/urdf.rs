//! Any text given to the URDF reader: a model or an error, never a panic.
#![no_main]

use std::path::Path;

use gantry_host::scene::urdf::ModelOptions;
use gantry_host::scene::{PackagePath, RobotModel};
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    if let Ok(text) = std::str::from_utf8(data) {
        // Meshes resolve under the (empty) fuzz folder: none is found, so
        // only the reader and the model checks are exercised.
        let packages = PackagePath::new(&[]);
        for floating_base in [false, true] {
            let options = ModelOptions {
                floating_base,
                ..ModelOptions::default()
            };
            let _ = RobotModel::parse(
                text,
                Path::new("/nonexistent/fuzz.urdf"),
                &packages,
                &options,
            );
        }
    }
});
