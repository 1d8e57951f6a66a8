//! Every host call with arbitrary arguments, decoded from the fuzzer's
//! bytes exactly as the host decodes the calls of a plugin process (NaN,
//! infinite, huge and negative numbers, wrong lengths, unknown handles), on
//! the physics scene's world: every failure is an error, and no call
//! panics — not even one the host's guard would catch and report as a
//! host bug.
#![no_main]

use std::cell::RefCell;
use std::path::Path;
use std::sync::atomic::AtomicBool;
use std::time::{Duration, Instant};

use gantry_host::collision::MeshCache;
use gantry_host::plugins::budget::CallBudget;
use gantry_host::plugins::host_api::{HostContext, Rejections};
use gantry_host::plugins::isolation::serve_raw;
use gantry_host::scene::load_scene;
use gantry_host::world::World;
use gantry_plugin_api::abi::RobotId;
use libfuzzer_sys::fuzz_target;

thread_local! {
    static WORLD: RefCell<World> = RefCell::new({
        let scene = load_scene(&Path::new(env!("CARGO_MANIFEST_DIR")).join("../../scenes/physics.toml"))
            .expect("the physics scene loads");
        World::with_physics(scene, MeshCache::default()).expect("its world builds")
    });
}

fuzz_target!(|data: &[u8]| {
    WORLD.with(|world| {
        let mut world = world.borrow_mut();
        let cancel = AtomicBool::new(false);
        let mut rejections = Rejections::default();
        let assigned = [RobotId(0)];
        let mut host = HostContext {
            world: &mut world,
            instance: "fuzz",
            assigned: &assigned,
            // A short budget: planning calls end quickly.
            budget: CallBudget::until(Instant::now() + Duration::from_millis(20)),
            cancel: &cancel,
            rejections: &mut rejections,
            host_bug: RefCell::new(None),
        };
        let mut reply = vec![0u8; 1 << 16];
        // Several calls per input, split at 0xFE bytes.
        for call in data.split(|&b| b == 0xFE) {
            serve_raw(&mut host, call, &mut reply);
            if let Some(bug) = host.host_bug.borrow().as_ref() {
                panic!("{bug}");
            }
        }
    });
});
