//! Any bytes given to the mesh reader as STL, COLLADA or OBJ: a triangle
//! mesh or an error, never a panic.
#![no_main]

use std::path::Path;

use gantry_host::collision::triangle_mesh;
use libfuzzer_sys::fuzz_target;

fuzz_target!(
    // Panics the reader catches itself stay quiet; one that escapes still
    // aborts the run (libfuzzer-sys catches it).
    init: std::panic::set_hook(Box::new(|_| {})),
    |data: &[u8]| {
    let Some((&kind, bytes)) = data.split_first() else {
        return;
    };
    let file = match kind % 3 {
        0 => "/nonexistent/fuzz.stl",
        1 => "/nonexistent/fuzz.dae",
        _ => "/nonexistent/fuzz.obj",
    };
    let _ = triangle_mesh(bytes, Path::new(file), &nalgebra::Vector3::new(1.0, 1.0, 1.0));
});
