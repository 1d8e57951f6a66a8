//! The replay viewer: one self-contained HTML file (no network, no CDN)
//! that shows a record in 3D — robots' links and obstacles, meshes
//! included — with play/pause, a time slider, speed, an orbit camera, the
//! end-effector traces and the scene's paths. The WebGL viewer itself is
//! `viewer.html` beside this file (Gantry's own); this module computes the
//! link poses of every frame by forward kinematics and embeds them.
//!
//! Links in a collision at a frame are drawn red, and the first failure of
//! the run's checks is marked on the time slider (replayed from the
//! record with the host's verifier).
//!
//! Opening `FILE.html#t=1.5` shows that instant, paused; the `<html>`
//! element's `data-state` attribute becomes `ready` once it has drawn (or
//! `error: …`), which the browser test reads.

use std::collections::HashMap;
use std::path::Path;

use nalgebra::{Isometry3, Vector3};
use serde::Serialize;

use super::recording::{PoseArray, Record, check_samples, pose_array};
use crate::collision::MeshCache;
use crate::kinematics::Workspace;
use crate::scene::format::ShapeSpec;
use crate::scene::{Scene, SceneObstacle, SceneRobot, Shape};

/// The viewer page, with `/*GANTRY_DATA*/null` where the data goes.
const TEMPLATE: &str = include_str!("viewer.html");

/// At most this many frames are embedded (longer records are thinned
/// evenly, keeping the last sample).
pub const MAX_FRAMES: usize = 2000;

/// A shape as the viewer draws it.
#[derive(Debug, Serialize)]
#[serde(tag = "type", rename_all = "snake_case")]
enum ViewShape {
    /// Full sizes along x, y, z.
    Box {
        size: [f32; 3],
    },
    Sphere {
        radius: f32,
    },
    /// Along z.
    Cylinder {
        radius: f32,
        length: f32,
    },
    /// Along z; `length` between the hemisphere centres.
    Capsule {
        radius: f32,
        length: f32,
    },
    /// An index into `meshes`.
    Mesh {
        mesh: usize,
    },
}

/// One drawn shape: which body it moves with, its offset and colour.
#[derive(Debug, Serialize)]
struct Part {
    body: usize,
    local: [f32; 7],
    shape: ViewShape,
    color: [f32; 3],
}

/// A triangle mesh, scale applied.
#[derive(Debug, Serialize)]
struct ViewMesh {
    positions: Vec<f32>,
    indices: Vec<u32>,
}

/// Everything the page shows.
#[derive(Debug, Serialize)]
struct ViewData {
    title: String,
    times: Vec<f64>,
    /// Body names (robot links as `robot/link`, obstacles by name).
    bodies: Vec<String>,
    /// Per body: one pose (static) or one per frame, flattened.
    tracks: Vec<Vec<f32>>,
    parts: Vec<Part>,
    meshes: Vec<ViewMesh>,
    /// Per robot: its end-effector (last link) positions per frame.
    traces: Vec<Vec<f32>>,
    /// The scene's paths as polylines.
    paths: Vec<Vec<f32>>,
    /// Plugins' overlays, each version from the frame it was drawn at.
    overlays: Vec<ViewOverlay>,
    /// Per frame: the bodies (robot links) in a collision, drawn red.
    collisions: Vec<Vec<usize>>,
    /// The first failure of the checks, marked on the time slider.
    first_failure: Option<ViewFailure>,
}

/// The first failure, as the page marks it.
#[derive(Debug, Serialize)]
struct ViewFailure {
    /// The frame at or after it.
    frame: usize,
    /// What it was, with its time.
    text: String,
}

/// One version of a plugin's overlay.
#[derive(Debug, Serialize)]
struct ViewOverlay {
    name: String,
    from_frame: usize,
    color: [f32; 3],
    /// Segment end points, x, y, z each.
    segments: Vec<f32>,
    /// Voxel centres, x, y, z each.
    voxels: Vec<f32>,
    /// The voxels' edge, m.
    voxel_size: f32,
}

/// Colours for robots (cycled) and obstacles.
const ROBOT_COLORS: [[f32; 3]; 4] = [
    [0.93, 0.55, 0.18],
    [0.25, 0.55, 0.85],
    [0.35, 0.70, 0.35],
    [0.80, 0.35, 0.60],
];
const OBSTACLE_COLOR: [f32; 3] = [0.62, 0.64, 0.68];
const FREE_COLOR: [f32; 3] = [0.85, 0.75, 0.30];

fn pose_f32(p: &PoseArray) -> [f32; 7] {
    p.map(|x| x as f32)
}

/// Meshes read through the collision module's cache, each converted for
/// the page once and referred to by its index in `meshes`.
struct Meshes<'a> {
    cache: MeshCache,
    /// The index in `meshes` of each cached shape (by its allocation).
    index: HashMap<*const (), usize>,
    meshes: &'a mut Vec<ViewMesh>,
}

impl Meshes<'_> {
    fn get(&mut self, file: &Path, scale: &Vector3<f64>) -> Result<usize, String> {
        let shape = self.cache.mesh(file, scale, false)?;
        let key = std::sync::Arc::as_ptr(&shape.0) as *const ();
        if let Some(&index) = self.index.get(&key) {
            return Ok(index);
        }
        let mesh = shape
            .as_trimesh()
            .ok_or_else(|| format!("mesh {}: no triangles", file.display()))?;
        let view = ViewMesh {
            positions: mesh
                .vertices()
                .iter()
                .flat_map(|v| [v.x, v.y, v.z])
                .collect(),
            indices: mesh.indices().iter().flatten().copied().collect(),
        };
        self.meshes.push(view);
        self.index.insert(key, self.meshes.len() - 1);
        Ok(self.meshes.len() - 1)
    }
}

/// A URDF shape for the viewer.
fn link_shape(shape: &Shape, meshes: &mut Meshes<'_>) -> Result<ViewShape, String> {
    Ok(match shape {
        Shape::Box { half_extents: h } => ViewShape::Box {
            size: [h.x, h.y, h.z].map(|x| (2.0 * x) as f32),
        },
        Shape::Sphere { radius } => ViewShape::Sphere {
            radius: *radius as f32,
        },
        Shape::Cylinder {
            radius,
            half_length,
        } => ViewShape::Cylinder {
            radius: *radius as f32,
            length: (2.0 * half_length) as f32,
        },
        Shape::Capsule {
            radius,
            half_length,
        } => ViewShape::Capsule {
            radius: *radius as f32,
            length: (2.0 * half_length) as f32,
        },
        Shape::Mesh { file, scale, .. } => ViewShape::Mesh {
            mesh: meshes.get(file, scale)?,
        },
    })
}

/// An obstacle's shape for the viewer (mesh paths as the scene resolved
/// them).
fn obstacle_shape(spec: &ShapeSpec, meshes: &mut Meshes<'_>) -> Result<ViewShape, String> {
    Ok(match spec {
        ShapeSpec::Box { size } => ViewShape::Box {
            size: size.map(|x| x as f32),
        },
        ShapeSpec::Sphere { radius } => ViewShape::Sphere {
            radius: *radius as f32,
        },
        ShapeSpec::Cylinder { radius, length } => ViewShape::Cylinder {
            radius: *radius as f32,
            length: *length as f32,
        },
        ShapeSpec::Capsule { radius, length } => ViewShape::Capsule {
            radius: *radius as f32,
            length: *length as f32,
        },
        ShapeSpec::Mesh { file, scale, .. } => ViewShape::Mesh {
            mesh: meshes.get(Path::new(file), &Vector3::from(*scale))?,
        },
    })
}

/// The frames shown: every sample, or `MAX_FRAMES` spread evenly.
fn frame_indices(samples: usize) -> Vec<usize> {
    if samples <= MAX_FRAMES {
        return (0..samples).collect();
    }
    (0..MAX_FRAMES)
        .map(|k| k * (samples - 1) / (MAX_FRAMES - 1))
        .collect()
}

/// What the page shows, gathered body by body.
struct Scenery<'m> {
    bodies: Vec<String>,
    tracks: Vec<Vec<f32>>,
    parts: Vec<Part>,
    traces: Vec<Vec<f32>>,
    meshes: Meshes<'m>,
}

impl Scenery<'_> {
    /// Robot `r`'s links, their poses at the embedded `frames` and its
    /// last link's trace.
    fn add_robot(
        &mut self,
        record: &Record,
        frames: &[usize],
        r: usize,
        robot: &SceneRobot,
    ) -> Result<(), String> {
        let model = &robot.model;
        if record.header.robots[r].joints.len() != model.dof() {
            return Err(format!(
                "robot `{}`: the record's joints differ from the scene's",
                robot.name
            ));
        }
        let color = ROBOT_COLORS[r % ROBOT_COLORS.len()];
        let mut ws = Workspace::new(model);
        let first = self.bodies.len();
        let mut link_tracks: Vec<Vec<f32>> =
            vec![Vec::with_capacity(frames.len() * 7); model.bodies.len()];
        let mut trace = Vec::with_capacity(frames.len() * 3);
        for &k in frames {
            let sample = &record.samples[k].robots[r];
            let base = sample.base.map_or(robot.base, |b| {
                Isometry3::from_parts(
                    nalgebra::Translation3::new(b[0], b[1], b[2]),
                    nalgebra::UnitQuaternion::from_quaternion(nalgebra::Quaternion::new(
                        b[6], b[3], b[4], b[5],
                    )),
                )
            });
            ws.forward(model, &base, &sample.q).map_err(|e| {
                format!("robot `{}` at t = {}: {e}", robot.name, record.samples[k].t)
            })?;
            for (b, track) in link_tracks.iter_mut().enumerate() {
                track.extend(pose_f32(&pose_array(&ws.pose(b))));
            }
            let tip = ws.frames[model.bodies.len() - 1].translation.vector;
            trace.extend([tip.x, tip.y, tip.z].map(|x| x as f32));
        }
        for (b, body) in model.bodies.iter().enumerate() {
            self.bodies.push(format!("{}/{}", robot.name, body.name));
            let geometry = if body.visuals.is_empty() {
                &body.collisions
            } else {
                &body.visuals
            };
            for g in geometry {
                // A visual mesh that cannot be read is left out (as the
                // loader warned); the rest of the robot is still shown.
                let shape = match link_shape(&g.shape, &mut self.meshes) {
                    Ok(shape) => shape,
                    Err(error) => {
                        log::warn!(
                            "viewer: robot `{}` link `{}`: {error}",
                            robot.name,
                            body.name
                        );
                        continue;
                    }
                };
                self.parts.push(Part {
                    body: first + b,
                    local: pose_f32(&pose_array(&g.origin)),
                    shape,
                    color,
                });
            }
        }
        self.tracks.extend(link_tracks);
        self.traces.push(trace);
        Ok(())
    }

    /// Obstacle `k`: its shape and, if it moves, its poses at the frames.
    fn add_obstacle(
        &mut self,
        record: &Record,
        frames: &[usize],
        k: usize,
        o: &SceneObstacle,
    ) -> Result<(), String> {
        let name = &o.name;
        let index = self.bodies.len();
        self.bodies.push(name.clone());
        let initial = record.header.objects[k].pose;
        let track: Vec<f32> = if o.moving || o.free.is_some() {
            frames
                .iter()
                .flat_map(|&f| {
                    let pose = record.samples[f]
                        .objects
                        .get(name)
                        .copied()
                        .unwrap_or(initial);
                    pose_f32(&pose)
                })
                .collect()
        } else {
            pose_f32(&initial).to_vec()
        };
        self.tracks.push(track);
        let color = if o.free.is_some() {
            FREE_COLOR
        } else {
            OBSTACLE_COLOR
        };
        self.parts.push(Part {
            body: index,
            local: [0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 1.0],
            shape: obstacle_shape(&o.shape, &mut self.meshes)
                .map_err(|e| format!("obstacle `{name}`: {e}"))?,
            color,
        });
        Ok(())
    }
}

/// Every overlay drawn in the record, shown from the first embedded frame
/// at or after its sample.
fn overlays(record: &Record, frames: &[usize]) -> Vec<ViewOverlay> {
    let mut overlays = Vec::new();
    for (k, sample) in record.samples.iter().enumerate() {
        let from_frame = frames
            .partition_point(|&f| f < k)
            .min(frames.len().saturating_sub(1));
        for (name, overlay) in &sample.overlays {
            overlays.push(ViewOverlay {
                name: name.clone(),
                from_frame,
                color: overlay.color,
                segments: overlay.segments.iter().map(|&x| x as f32).collect(),
                voxels: overlay.voxels.iter().map(|&x| x as f32).collect(),
                voxel_size: overlay.voxel_size as f32,
            });
        }
    }
    overlays
}

/// The checks of the run, replayed from the record: per embedded frame the
/// bodies (indices into `bodies`, named `robot/link`) in a failing
/// collision, and the first failure (every sample is checked, so a contact
/// between two embedded frames is still found).
fn collisions(
    record: &Record,
    scene: &Scene,
    frames: &[usize],
    bodies: &[String],
    meshes: &MeshCache,
) -> Result<(Vec<Vec<usize>>, Option<ViewFailure>), String> {
    let index: HashMap<&str, usize> = bodies
        .iter()
        .enumerate()
        .map(|(i, name)| (name.as_str(), i))
        .collect();
    let mut per_frame = vec![Vec::new(); frames.len()];
    let verifier = check_samples(record, scene, &mut meshes.clone(), |k, verifier, _| {
        if let Ok(f) = frames.binary_search(&k) {
            per_frame[f] = verifier
                .touching()
                .iter()
                .filter_map(|(r, link)| {
                    index
                        .get(format!("{}/{link}", scene.robots[*r].name).as_str())
                        .copied()
                })
                .collect();
        }
    })?;
    let first = verifier.first_failure(None).map(|failure| ViewFailure {
        frame: frames
            .partition_point(|&f| record.samples[f].t < failure.time)
            .min(frames.len().saturating_sub(1)),
        text: failure.to_string(),
    });
    Ok((per_frame, first))
}

/// Writes the viewer page for `record` (of a run of `scene`) to `out`.
pub fn write_html(
    record: &Record,
    scene: &Scene,
    out: &Path,
    meshes: &MeshCache,
) -> Result<(), String> {
    let header = &record.header;
    if header.robots.len() != scene.robots.len() || header.objects.len() != scene.obstacles.len() {
        return Err(format!(
            "the record has {} robots and {} objects but the scene {} has {} and {}: not the scene it was recorded from",
            header.robots.len(),
            header.objects.len(),
            scene.file.display(),
            scene.robots.len(),
            scene.obstacles.len()
        ));
    }
    let frames = frame_indices(record.samples.len());
    let mut mesh_list = Vec::new();
    let mut scenery = Scenery {
        bodies: Vec::new(),
        tracks: Vec::new(),
        parts: Vec::new(),
        traces: Vec::new(),
        meshes: Meshes {
            cache: meshes.clone(),
            index: HashMap::new(),
            meshes: &mut mesh_list,
        },
    };
    for (r, robot) in scene.robots.iter().enumerate() {
        scenery.add_robot(record, &frames, r, robot)?;
    }
    for (k, o) in scene.obstacles.iter().enumerate() {
        scenery.add_obstacle(record, &frames, k, o)?;
    }
    let paths = scene
        .paths
        .iter()
        .map(|p| {
            (0..=100)
                .flat_map(|i| {
                    let t = p.points.sample(f64::from(i) / 100.0).translation.vector;
                    [t.x, t.y, t.z].map(|x| x as f32)
                })
                .collect()
        })
        .collect();
    let Scenery {
        bodies,
        tracks,
        parts,
        traces,
        ..
    } = scenery;
    let (collisions, first_failure) = collisions(record, scene, &frames, &bodies, meshes)?;
    let data = ViewData {
        title: format!("{} — Gantry replay", scene.file.display()),
        times: frames.iter().map(|&k| record.samples[k].t).collect(),
        bodies,
        tracks,
        parts,
        meshes: mesh_list,
        traces,
        paths,
        overlays: overlays(record, &frames),
        collisions,
        first_failure,
    };
    let json = serde_json::to_string(&data).map_err(|e| e.to_string())?;
    // `</` cannot close the script element from inside the data.
    let json = json.replace("</", "<\\/");
    let page = TEMPLATE.replacen("/*GANTRY_DATA*/null", &json, 1);
    std::fs::write(out, page).map_err(|e| format!("cannot write {}: {e}", out.display()))
}
