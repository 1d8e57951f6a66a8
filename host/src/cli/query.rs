//! `gantry query SCENE` (or `--urdf FILE`): kinematics and dynamics on
//! demand, as JSON Lines. Each request line gets exactly one answer line; a
//! bad request gets `{"error": "..."}` and the next line is read as usual.
//!
//! Requests (joint maps name → value; missing joints are 0, unknown ones an
//! error; `robot` may be left out when there is one robot; `base` is
//! `[x, y, z, qx, qy, qz, qw]`, default the robot's scene pose):
//! - `{"op":"fk","robot":R,"frame":F,"q":{…}}` → `{"position","rotation","joints","jacobian"}`
//! - `{"op":"com","robot":R,"q":{…}}` → `{"com","mass","jacobian"}`
//! - `{"op":"rnea","robot":R,"q":{…},"v":{…},"a":{…}}` → `{"tau":{joint: value}}`
//! - `{"op":"mass_matrix","robot":R,"q":{…}}` → `{"joints","B"}`
//! - `{"op":"collide","robot":R,"q":{…},"t":T,"others":{R2:{…}}}` → `{"collision","pairs"}`
//!   (against the scene's obstacles at time T, the other robots, and
//!   self-collision; each other robot stands where `others` puts it, or
//!   else on its scene trajectory at T, or else at its initial q)
//! - `{"op":"distance","robot":R,"q":{…},"t":T,"others":{…}}` → `{"distance","pair","points"}`
//! - `{"op":"ik","robot":R,"frame":F,"position":[…],"quaternion":[x,y,z,w],"q":{seed},
//!   "restarts":N,"seed":S}` → `{"q","status","iterations","error"}`

use std::io::{BufRead, Write};
use std::path::PathBuf;

use anyhow::Context;
use clap::Args;
use nalgebra::{DMatrix, Isometry3, Matrix3xX, Matrix6xX, Translation3, Vector3};
use serde_json::{Map, Value, json};

use crate::collision::{CollisionWorld, MeshCache};
use crate::kinematics::Workspace;
use crate::kinematics::ik::{IkGoal, IkOptions, IkTask, MAX_RESTARTS, unit_quaternion};
use crate::scene::urdf::ModelOptions;
use crate::scene::{RobotModel, Scene, load_scene_with};

/// Arguments of `gantry query`.
#[derive(Debug, Args)]
pub struct QueryArgs {
    /// The scene whose robots are queried.
    #[arg(required_unless_present = "urdf", conflicts_with = "urdf")]
    scene: Option<PathBuf>,
    /// Query one robot from this URDF, at the origin, instead of a scene.
    #[arg(long, value_name = "FILE")]
    urdf: Option<PathBuf>,
    /// With `--urdf`: give the robot a free 6-DOF base.
    #[arg(long, requires = "urdf")]
    floating_base: bool,
    #[command(flatten)]
    packages: super::PackageDirs,
}

/// Everything requests are answered from: the scene (one robot at the
/// origin with `--urdf`), a kinematics workspace per robot, and the
/// collision world, built on the first collision request.
struct Robots {
    scene: Scene,
    workspaces: Vec<Workspace>,
    collision: Option<CollisionWorld>,
}

/// A query session on one scene: answers request lines.
pub struct QuerySession {
    robots: Robots,
}

impl QuerySession {
    /// A session on `scene`'s robots.
    pub fn new(scene: Scene) -> Self {
        QuerySession {
            robots: Robots {
                workspaces: scene
                    .robots
                    .iter()
                    .map(|r| Workspace::new(&r.model))
                    .collect(),
                scene,
                collision: None,
            },
        }
    }

    /// The answer (one JSON line) to request line `line`, number `number`
    /// of the input (for its error message).
    pub fn answer_line(&mut self, line: &str, number: usize) -> String {
        let answer = match serde_json::from_str::<Value>(line) {
            Ok(Value::Object(request)) => self.robots.answer(&request),
            Ok(_) => Err("a request must be a JSON object".to_owned()),
            Err(e) => Err(format!("line {number}: not JSON: {e}")),
        };
        match answer {
            Ok(value) => value.to_string(),
            Err(message) => json!({ "error": message }).to_string(),
        }
    }
}

/// Runs the query loop on stdin/stdout.
pub fn query(args: &QueryArgs) -> anyhow::Result<i32> {
    let scene = match (&args.scene, &args.urdf) {
        (_, Some(urdf)) => {
            let options = ModelOptions {
                floating_base: args.floating_base,
                ..ModelOptions::default()
            };
            Scene::of_robot(RobotModel::load(
                urdf,
                &args.packages.search_path(),
                &options,
            )?)
        }
        (Some(scene), None) => load_scene_with(scene, &args.packages.search_path())?,
        (None, None) => anyhow::bail!("give a scene file or --urdf FILE"),
    };
    let mut session = QuerySession::new(scene);
    let stdin = std::io::stdin();
    let mut out = std::io::BufWriter::new(std::io::stdout().lock());
    for (number, line) in stdin.lock().lines().enumerate() {
        let line = line.context("cannot read standard input")?;
        if line.trim().is_empty() {
            continue;
        }
        writeln!(out, "{}", session.answer_line(&line, number + 1))?;
        out.flush()?;
    }
    Ok(0)
}

impl Robots {
    fn answer(&mut self, request: &Map<String, Value>) -> Result<Value, String> {
        let op = request
            .get("op")
            .and_then(Value::as_str)
            .ok_or("the request needs an \"op\"")?;
        let gravity = Vector3::from(self.scene.settings.gravity);
        let time = match request.get("t") {
            Some(t) => t
                .as_f64()
                .filter(|t| t.is_finite())
                .ok_or("\"t\" must be a number of seconds")?,
            None => 0.0,
        };
        if matches!(op, "collide" | "distance") {
            self.place_robots(request.get("others"))?;
        }
        let r = self.robot(request)?;
        let robot = &self.scene.robots[r];
        let (model, ws) = (&robot.model, &mut self.workspaces[r]);
        let base = match request.get("base") {
            Some(value) => pose(value)?,
            None => robot.base,
        };
        let joint_names: Vec<&str> = model.joints.iter().map(|j| j.name.as_str()).collect();
        let q = named_vector(model, &joint_names, request.get("q"), "q")?;
        ws.forward(model, &base, &q).map_err(|e| e.to_string())?;
        // Velocity variables: the floating base's six, if any, then the joints.
        let names = model.velocity_names();
        let n = model.nv();
        match op {
            "fk" => {
                let body = frame_body(request, op, model, &robot.name)?;
                let mut jacobian = Matrix6xX::zeros(n);
                ws.frame_jacobian(model, body, &mut jacobian)
                    .map_err(|e| e.to_string())?;
                let f = &ws.frames[body];
                let r = f.rotation;
                Ok(json!({
                    "position": f.translation.vector.as_slice(),
                    "rotation": rows(r.matrix().nrows(), r.matrix().ncols(), |i, j| r.matrix()[(i, j)]),
                    "joints": names,
                    "jacobian": rows(6, n, |i, j| jacobian[(i, j)]),
                }))
            }
            "com" => {
                let (mass, com) = ws.center_of_mass(model);
                let mut jacobian = Matrix3xX::zeros(n);
                ws.com_jacobian(model, &mut jacobian)
                    .map_err(|e| e.to_string())?;
                Ok(json!({
                    "com": com.as_slice(),
                    "mass": mass,
                    "joints": names,
                    "jacobian": rows(3, n, |i, j| jacobian[(i, j)]),
                }))
            }
            "rnea" => {
                let v = named_vector(model, &names, request.get("v"), "v")?;
                let a = named_vector(model, &names, request.get("a"), "a")?;
                let mut tau = vec![0.0; n];
                ws.inverse_dynamics(model, &v, &a, &gravity, &mut tau)
                    .map_err(|e| e.to_string())?;
                if let Some(bad) = tau.iter().find(|t| !t.is_finite()) {
                    return Err(format!(
                        "the joint efforts overflow ({bad}): the velocities or accelerations are too large"
                    ));
                }
                let tau: Map<String, Value> = names
                    .iter()
                    .zip(&tau)
                    .map(|(k, t)| ((*k).to_owned(), json!(t)))
                    .collect();
                Ok(json!({ "tau": tau }))
            }
            "mass_matrix" => {
                let mut b = DMatrix::zeros(n, n);
                ws.mass_matrix(model, &mut b).map_err(|e| e.to_string())?;
                Ok(json!({ "joints": names, "B": rows(n, n, |i, j| b[(i, j)]) }))
            }
            "collide" | "distance" => {
                let world = self.collision.as_ref().ok_or("no collision model")?;
                let (collision, obstacles) = (&world.robots[r], &world.obstacles);
                if op == "collide" {
                    let pairs = collision.collisions(ws, obstacles, time, false);
                    let pairs: Vec<[&String; 2]> =
                        pairs.iter().map(|c| [&c.link, &c.other]).collect();
                    Ok(json!({ "collision": !pairs.is_empty(), "pairs": pairs }))
                } else {
                    let p = collision
                        .min_distance(ws, obstacles, time)
                        .ok_or("no obstacle (or no collision shape) to measure a distance to")?;
                    Ok(json!({
                        "distance": p.distance,
                        "pair": [p.pair.0, p.pair.1],
                        "points": [p.points.0.as_slice(), p.points.1.as_slice()],
                    }))
                }
            }
            "ik" => {
                let body = frame_body(request, op, model, &robot.name)?;
                let task = IkTask {
                    body,
                    point: Vector3::zeros(),
                    goal: ik_goal(request)?,
                };
                let count = |key: &str| request.get(key).and_then(Value::as_u64).unwrap_or(0);
                let restarts = count("restarts");
                if restarts > MAX_RESTARTS as u64 {
                    return Err(format!(
                        "\"restarts\" must be at most {MAX_RESTARTS}, not {restarts}"
                    ));
                }
                let options = IkOptions {
                    restarts: restarts as usize,
                    seed: count("seed"),
                    ..IkOptions::default()
                };
                let s = ws
                    .inverse_kinematics(model, &base, &[task], &q, &options)
                    .map_err(|e| e.to_string())?;
                let solution: Map<String, Value> = joint_names
                    .iter()
                    .zip(&s.q)
                    .map(|(k, v)| ((*k).to_owned(), json!(v)))
                    .collect();
                let (t, r) = (&s.base.translation, &s.base.rotation);
                Ok(json!({
                    "q": solution,
                    "base": [t.x, t.y, t.z, r.i, r.j, r.k, r.w],
                    "status": s.status.as_str(),
                    "iterations": s.iterations,
                    "error": s.error,
                }))
            }
            other => Err(format!(
                "unknown op `{other}`; known: fk, com, rnea, mass_matrix, collide, distance, ik"
            )),
        }
    }

    /// Builds the collision world on first use, then puts each other
    /// robot where `others` says (a map robot name → joint map), or else
    /// where the scene has it: on its trajectory at the query's time, or
    /// at its initial configuration.
    fn place_robots(&mut self, others: Option<&Value>) -> Result<(), String> {
        let scene = &self.scene;
        if self.collision.is_none() {
            self.collision = Some(CollisionWorld::from_scene(
                scene,
                &mut MeshCache::default(),
            )?);
        }
        let world = self.collision.as_mut().expect("built above");
        let others = match others {
            Some(Value::Object(map)) => map.clone(),
            Some(_) => return Err("\"others\" must map robot names to joint maps".to_owned()),
            None => Map::new(),
        };
        if let Some(unknown) = others
            .keys()
            .find(|k| !scene.robots.iter().any(|r| &r.name == *k))
        {
            return Err(format!(
                "\"others\" names no robot of the scene: `{unknown}`"
            ));
        }
        for (r, robot) in scene.robots.iter().enumerate() {
            match (others.get(&robot.name), &robot.trajectory) {
                (Some(q), _) => {
                    let names: Vec<&str> =
                        robot.model.joints.iter().map(|j| j.name.as_str()).collect();
                    let q = named_vector(&robot.model, &names, Some(q), &robot.name)?;
                    world.hold_robot(r, robot.base, &q);
                }
                (None, Some(path)) => world.set_robot_path(r, robot.base, path.clone()),
                (None, None) => world.hold_robot(r, robot.base, &robot.initial),
            }
        }
        Ok(())
    }

    /// The index of the robot a request names (or of the only one).
    fn robot(&self, request: &Map<String, Value>) -> Result<usize, String> {
        let robots = &self.scene.robots;
        match request.get("robot") {
            Some(Value::String(name)) => {
                robots.iter().position(|r| &r.name == name).ok_or_else(|| {
                    let known: Vec<&str> = robots.iter().map(|r| r.name.as_str()).collect();
                    format!("no robot `{name}`; robots: {}", known.join(", "))
                })
            }
            Some(_) => Err("\"robot\" must be a robot name".to_owned()),
            None if robots.len() == 1 => Ok(0),
            None => Err(format!(
                "the scene has {} robots: name one with \"robot\"",
                robots.len()
            )),
        }
    }
}

/// The goal of an `ik` request: its `position`, its `quaternion`, or both.
fn ik_goal(request: &Map<String, Value>) -> Result<IkGoal, String> {
    let position = request
        .get("position")
        .map(|v| numbers::<3>(v, "position"))
        .transpose()?;
    let rotation = request
        .get("quaternion")
        .map(|v| numbers::<4>(v, "quaternion"))
        .transpose()?
        .map(unit_quaternion)
        .transpose()?;
    match (position, rotation) {
        (Some(p), Some(r)) => Ok(IkGoal::Pose(Isometry3::from_parts(
            Translation3::from(p),
            r,
        ))),
        (Some(p), None) => Ok(IkGoal::Position(Vector3::from(p))),
        (None, Some(r)) => Ok(IkGoal::Orientation(r)),
        (None, None) => Err("\"ik\" needs a \"position\" and/or a \"quaternion\"".to_owned()),
    }
}

/// The body of the link a request's `"frame"` names.
fn frame_body(
    request: &Map<String, Value>,
    op: &str,
    model: &RobotModel,
    robot: &str,
) -> Result<usize, String> {
    let frame = request
        .get("frame")
        .and_then(Value::as_str)
        .ok_or_else(|| format!("\"{op}\" needs a \"frame\" (a link name)"))?;
    model
        .body_index(frame)
        .ok_or_else(|| format!("robot `{robot}` has no link `{frame}`"))
}

/// A map `{name: value}` as a vector ordered as `names` (missing entries
/// are 0).
fn named_vector(
    model: &RobotModel,
    names: &[&str],
    value: Option<&Value>,
    what: &str,
) -> Result<Vec<f64>, String> {
    let mut q = vec![0.0; names.len()];
    let Some(value) = value else { return Ok(q) };
    let map = value
        .as_object()
        .ok_or_else(|| format!("\"{what}\" must be an object of joint values"))?;
    for (name, v) in map {
        let index = names.iter().position(|j| j == name).ok_or_else(|| {
            format!(
                "\"{what}\": robot `{}` has no {} `{name}`",
                model.name,
                if names.len() == model.dof() {
                    "actuated joint"
                } else {
                    "velocity variable"
                }
            )
        })?;
        q[index] = v
            .as_f64()
            .filter(|x| x.is_finite())
            .ok_or_else(|| format!("\"{what}\".{name} must be a finite number"))?;
    }
    Ok(q)
}

/// A JSON array of exactly `N` finite numbers.
fn numbers<const N: usize>(value: &Value, what: &str) -> Result<[f64; N], String> {
    let values: Vec<f64> = value
        .as_array()
        .map(|a| a.iter().filter_map(Value::as_f64).collect())
        .unwrap_or_default();
    values
        .try_into()
        .ok()
        .filter(|v: &[f64; N]| v.iter().all(|x| x.is_finite()))
        .ok_or_else(|| format!("\"{what}\" must be {N} finite numbers"))
}

/// `[x, y, z, qx, qy, qz, qw]` as an isometry.
fn pose(value: &Value) -> Result<Isometry3<f64>, String> {
    let numbers: Option<Vec<f64>> = value
        .as_array()
        .map(|a| a.iter().filter_map(Value::as_f64).collect());
    match numbers.as_deref() {
        Some(&[x, y, z, qx, qy, qz, qw]) if [x, y, z].iter().all(|v| v.is_finite()) => {
            let rotation =
                unit_quaternion([qx, qy, qz, qw]).map_err(|e| format!("\"base\": {e}"))?;
            Ok(Isometry3::from_parts(Translation3::new(x, y, z), rotation))
        }
        _ => Err("\"base\" must be [x, y, z, qx, qy, qz, qw]".to_owned()),
    }
}

/// A matrix as a JSON array of rows.
fn rows(n: usize, m: usize, at: impl Fn(usize, usize) -> f64) -> Value {
    Value::Array(
        (0..n)
            .map(|i| Value::Array((0..m).map(|j| json!(at(i, j))).collect()))
            .collect(),
    )
}
