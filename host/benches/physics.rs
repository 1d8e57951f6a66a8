//! Real-time factor of the dynamics: LWR4 arms at 240 Hz under PD control
//! (gravity compensation, torque limits), new targets every step, the
//! ground on (every link checked against it every step), through
//! `World::advance` as a run steps it: `cargo bench -p gantry-host --bench
//! physics`. Prints simulated seconds per wall-clock second for 1 and 16
//! arms, with a free box falling among them (rapier3d stepping too), and
//! for the NAO-sized humanoid of `scenes/humanoid-stand.toml` at 500 Hz (a
//! floating base on eight sole-corner contacts, its arms swinging).

use std::path::Path;
use std::time::Instant;

use gantry_host::scene::parse_scene;
use gantry_host::world::World;
use gantry_plugin_api::abi::RobotId;

const RATE: f64 = 240.0;

/// A scene of `arms` LWR4s in a grid, and a falling box when `with_box`.
fn scene(arms: usize, with_box: bool) -> World {
    let mut text = format!(
        "[simulation]\ndt = {}\nphysics = true\nground = true\n",
        1.0 / RATE
    );
    for k in 0..arms {
        let (x, y) = ((k % 4) as f64, (k / 4) as f64);
        text += &format!(
            "[[robot]]\nname = \"arm{k}\"\nurdf = \"../robots/lwr4.urdf\"\nposition = [{x}, {y}, 0]\n\
             initial = {{ a2 = 0.5, a3 = -1.0 }}\n"
        );
    }
    if with_box {
        text += "[[obstacle]]\nname = \"box\"\nshape = { type = \"box\", size = [0.2, 0.2, 0.2] }\n\
                 position = [0.5, 0.5, 2.0]\nmass = 2.0\n";
    }
    let file = Path::new(env!("CARGO_MANIFEST_DIR")).join("../scenes/bench/physics.toml");
    World::with_physics(
        parse_scene(&file, &text).expect("the bench scene parses"),
        Default::default(),
    )
    .expect("the dynamics build")
}

/// Simulated seconds per wall-clock second over `seconds` of simulation at
/// `rate` Hz, every robot's joints `moving` swinging by 0.3 rad about where
/// they started.
fn real_time_factor(world: &mut World, seconds: f64, rate: f64, moving: &[usize]) -> f64 {
    let steps = (seconds * rate) as usize;
    let initial: Vec<Vec<f64>> = world.robots.iter().map(|r| r.positions.clone()).collect();
    let mut target = initial[0].clone();
    let start = Instant::now();
    for k in 0..steps {
        let t = k as f64 / rate;
        for (r, start) in initial.iter().enumerate() {
            for &j in moving {
                target[j] = start[j] + 0.3 * (std::f64::consts::TAU * 0.5 * t + j as f64).sin();
            }
            world
                .set_targets(RobotId(r as u32), &target)
                .expect("valid targets");
        }
        world.advance();
    }
    seconds / start.elapsed().as_secs_f64()
}

/// The standing humanoid of `scenes/humanoid-stand.toml`.
fn humanoid() -> World {
    let file = Path::new(env!("CARGO_MANIFEST_DIR")).join("../scenes/humanoid-stand.toml");
    let text = std::fs::read_to_string(&file).expect("the scene is there");
    World::with_physics(
        parse_scene(&file, &text).expect("the scene parses"),
        Default::default(),
    )
    .expect("the dynamics build")
}

fn main() {
    // `cargo bench` passes `--bench`; a filter argument is ignored.
    println!("Real-time factor at {RATE} Hz, PD control, ground contact on (one core):");
    for (arms, with_box, seconds) in [(1, false, 60.0), (16, false, 10.0), (16, true, 10.0)] {
        let mut world = scene(arms, with_box);
        let all: Vec<usize> = (0..7).collect();
        real_time_factor(&mut world, 1.0, RATE, &all); // warm-up
        let factor = real_time_factor(&mut world, seconds, RATE, &all);
        let what = if with_box {
            " + a free box (rapier3d)"
        } else {
            ""
        };
        println!(
            "  {arms:>2} LWR4 arm{}{what}: {factor:>8.0}x real time ({:.2} us per step)",
            if arms == 1 { " " } else { "s" },
            1e6 / (factor * RATE)
        );
    }
    let mut world = humanoid();
    let rate = 1.0 / world.scene.settings.dt;
    let model = &world.scene.robots[0].model;
    let arms: Vec<usize> = (0..model.dof())
        .filter(|&j| model.joints[j].name.contains("Shoulder"))
        .collect();
    let dof = model.dof();
    real_time_factor(&mut world, 1.0, rate, &arms); // settle
    let factor = real_time_factor(&mut world, 20.0, rate, &arms);
    let contacts = world.physics().map_or(0, |p| p.contact_forces(0).len());
    println!(
        "  NAO-sized humanoid ({dof} joints + a floating base, {contacts} sole contacts) at {rate} Hz: \
         {factor:>6.0}x real time ({:.2} us per step)",
        1e6 / (factor * rate)
    );
}
