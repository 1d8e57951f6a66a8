//! The record of a run (`gantry run SCENE --record FILE`): every robot's
//! joint state and every moving object's pose at every step, plus the
//! graph streams, written as the run goes so that a crash or a failing
//! plugin loses nothing already simulated.
//!
//! # Format (JSON Lines, version 1)
//!
//! One JSON object per line. The first line is the header:
//!
//! ```json
//! {"format":"gantry-record","version":1,"scene":"scenes/demo.toml","dt":0.01,
//!  "seed":7,"gravity":[0,0,-9.81],
//!  "robots":[{"name":"arm","urdf":"scenes/robots/lwr4.urdf","joints":["a1",…],
//!             "base":[x,y,z,qx,qy,qz,qw],"floating_base":false}],
//!  "objects":[{"name":"wall","shape":{…},"pose":[x,y,z,qx,qy,qz,qw],
//!              "moving":false,"free":false}]}
//! ```
//!
//! Then one line per recorded instant, the first at time 0 before any step:
//!
//! ```json
//! {"t":0.01,"robots":[{"q":[…],"v":[…],"effort":[…]}],
//!  "objects":{"ball":[x,y,z,qx,qy,qz,qw]},"graphs":{"planner/error":0.002}}
//! ```
//!
//! `q`, `v` and `effort` follow the header's joint order (rad, rad/s, N·m;
//! m, m/s, N for prismatic joints); a floating-base robot's line also has
//! `"base"`. A robot under physics touching something has `"contacts"`
//! (`[{"link": index, "point": [x, y, z], "force": [fx, fy, fz],
//! "sliding": true}]`, world frame, what each contact exerted on the link
//! over the step; `sliding` only when it slid) and `"cop"`, their centre
//! of pressure (the measured ZMP). `objects` holds the moving obstacles and free bodies only
//! (the others stay at their header pose); `graphs` the streams written
//! during that step; `overlays`, when a plugin drew some that step,
//! `{"name": {"color": [r, g, b], "segments": [x, y, z, x, y, z, …]}}`,
//! or for voxels `{"color": …, "segments": [], "voxels": [x, y, z, …],
//! "voxel_size": edge}` (cube centres).
//! Poses are x, y, z (m) then the unit quaternion qx, qy,
//! qz, qw. Positions are in the world frame, z up.
//!
//! A reader takes every complete line: a run killed midway leaves a record
//! that loads up to its last written step ([`Record::read`]). `gantry replay
//! RECORD --json FILE` rewrites it as one JSON document of columns (a time
//! array, per robot the joint names and a values array per joint).

use std::collections::BTreeMap;
use std::io::{BufRead, BufWriter, Write};
use std::path::{Path, PathBuf};

use nalgebra::Isometry3;
use serde::{Deserialize, Serialize};

use crate::collision::MeshCache;
use crate::scene::Scene;
use crate::scene::format::ShapeSpec;
use crate::verify::Verifier;
use crate::world::{Overlay, World};

/// A pose as `[x, y, z, qx, qy, qz, qw]`.
pub type PoseArray = [f64; 7];

/// An isometry as a [`PoseArray`].
pub fn pose_array(pose: &Isometry3<f64>) -> PoseArray {
    let t = pose.translation.vector;
    let q = pose.rotation.quaternion();
    [t.x, t.y, t.z, q.i, q.j, q.k, q.w]
}

/// A [`PoseArray`] as an isometry.
pub fn isometry(p: &PoseArray) -> Isometry3<f64> {
    let rotation = nalgebra::UnitQuaternion::from_quaternion(nalgebra::Quaternion::new(
        p[6], p[3], p[4], p[5],
    ));
    Isometry3::from_parts(nalgebra::Translation3::new(p[0], p[1], p[2]), rotation)
}

/// The record's first line.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Header {
    /// Always `"gantry-record"`.
    pub format: String,
    /// Format version (1).
    pub version: u32,
    /// The scene file.
    pub scene: PathBuf,
    /// Simulation step, s.
    pub dt: f64,
    /// The run's seed.
    pub seed: u64,
    /// Gravity, m/s².
    pub gravity: [f64; 3],
    /// The robots, in scene order.
    pub robots: Vec<RobotHeader>,
    /// Every obstacle, in scene order.
    pub objects: Vec<ObjectHeader>,
}

/// A robot in the header.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct RobotHeader {
    /// Scene name.
    pub name: String,
    /// Its URDF file.
    pub urdf: PathBuf,
    /// Joint names: the order of `q`, `v` and `effort`.
    pub joints: Vec<String>,
    /// Base pose.
    pub base: PoseArray,
    /// Whether the base is free (then each sample has `base`).
    pub floating_base: bool,
}

/// An obstacle in the header.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ObjectHeader {
    /// Scene name.
    pub name: String,
    /// Its shape (as in the scene file; mesh paths resolved).
    pub shape: ShapeSpec,
    /// Pose at time 0.
    pub pose: PoseArray,
    /// Follows a trajectory.
    pub moving: bool,
    /// A free body under physics.
    pub free: bool,
}

/// One robot's state in a sample.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct RobotSample {
    /// Joint positions.
    pub q: Vec<f64>,
    /// Joint velocities.
    pub v: Vec<f64>,
    /// Motor efforts (0 for kinematic robots).
    pub effort: Vec<f64>,
    /// Base pose (floating-base robots only).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub base: Option<PoseArray>,
    /// Under physics: what each contact exerted over the last step.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub contacts: Vec<ContactSample>,
    /// Under physics: the centre of pressure of the contacts (the measured
    /// ZMP), when the robot touches something.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub cop: Option<[f64; 3]>,
}

/// One contact's force in a sample.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ContactSample {
    /// The link's index in the robot's URDF link order.
    pub link: usize,
    /// Where it acted, world, m.
    pub point: [f64; 3],
    /// The force on the link, world axes, N.
    pub force: [f64; 3],
    /// Whether it slid.
    #[serde(default, skip_serializing_if = "std::ops::Not::not")]
    pub sliding: bool,
}

/// One instant of the run.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Sample {
    /// Simulation time, s.
    pub t: f64,
    /// Every robot, in header order.
    pub robots: Vec<RobotSample>,
    /// Moving obstacles and free bodies by name.
    #[serde(default)]
    pub objects: BTreeMap<String, PoseArray>,
    /// Graph values written during the step, by stream name.
    #[serde(default)]
    pub graphs: BTreeMap<String, f64>,
    /// Viewer overlays drawn during the step, by name (each replaces the
    /// one of that name until redrawn; no segments clear it).
    #[serde(default, skip_serializing_if = "BTreeMap::is_empty")]
    pub overlays: BTreeMap<String, Overlay>,
}

/// Writes a record as the run goes.
pub struct Recorder {
    out: BufWriter<std::fs::File>,
    file: PathBuf,
    sample: Sample,
}

impl Recorder {
    /// Creates `file` and writes the header and the sample at time 0.
    pub fn create(file: &Path, world: &World) -> std::io::Result<Self> {
        let scene = &world.scene;
        let header = Header {
            format: "gantry-record".to_owned(),
            version: 1,
            // Absolute, so the record finds its scene from any folder.
            scene: std::path::absolute(&scene.file).unwrap_or_else(|_| scene.file.clone()),
            dt: scene.settings.dt,
            seed: scene.settings.seed,
            gravity: scene.settings.gravity,
            robots: scene
                .robots
                .iter()
                .map(|r| RobotHeader {
                    name: r.name.clone(),
                    urdf: r.model.file.clone(),
                    joints: r.model.joints.iter().map(|j| j.name.clone()).collect(),
                    base: pose_array(&r.base),
                    floating_base: r.model.floating_base,
                })
                .collect(),
            objects: scene
                .obstacles
                .iter()
                .enumerate()
                .map(|(k, o)| ObjectHeader {
                    name: o.name.clone(),
                    shape: o.shape.clone(),
                    pose: pose_array(&world.obstacle_pose(k)),
                    moving: o.moving,
                    free: o.free.is_some(),
                })
                .collect(),
        };
        let mut out = BufWriter::new(std::fs::File::create(file)?);
        serde_json::to_writer(&mut out, &header)?;
        out.write_all(b"\n")?;
        let mut recorder = Recorder {
            out,
            file: file.to_path_buf(),
            sample: Sample {
                t: 0.0,
                robots: Vec::new(),
                objects: BTreeMap::new(),
                graphs: BTreeMap::new(),
                overlays: BTreeMap::new(),
            },
        };
        recorder.write(world, &BTreeMap::new())?;
        Ok(recorder)
    }

    /// The file being written.
    pub fn file(&self) -> &Path {
        &self.file
    }

    /// Appends the world's current state and this step's graph values, and
    /// hands the line to the operating system (so that it survives the
    /// process being killed).
    pub fn write(&mut self, world: &World, graphs: &BTreeMap<String, f64>) -> std::io::Result<()> {
        let sample = &mut self.sample;
        sample.t = world.time();
        sample
            .robots
            .resize_with(world.robots.len(), || RobotSample {
                q: Vec::new(),
                v: Vec::new(),
                effort: Vec::new(),
                base: None,
                contacts: Vec::new(),
                cop: None,
            });
        for (r, ((out, state), robot)) in sample
            .robots
            .iter_mut()
            .zip(&world.robots)
            .zip(&world.scene.robots)
            .enumerate()
        {
            out.q.clone_from(&state.positions);
            out.v.clone_from(&state.velocities);
            out.effort.clone_from(&state.efforts);
            out.base = robot.model.floating_base.then(|| pose_array(&state.base));
            out.contacts.clear();
            out.cop = None;
            if let Some(physics) = world.physics() {
                out.contacts
                    .extend(physics.contact_forces(r).iter().map(|a| ContactSample {
                        link: a.body,
                        point: a.point.into(),
                        force: a.force.into(),
                        sliding: a.sliding,
                    }));
                out.cop = physics.center_of_pressure(r).map(Into::into);
            }
        }
        sample.objects.clear();
        for (k, o) in world.scene.obstacles.iter().enumerate() {
            if o.moving || o.free.is_some() {
                sample
                    .objects
                    .insert(o.name.clone(), pose_array(&world.obstacle_pose(k)));
            }
        }
        sample.graphs.clone_from(graphs);
        sample.overlays.clone_from(&world.overlays);
        serde_json::to_writer(&mut self.out, &self.sample)?;
        self.out.write_all(b"\n")?;
        self.out.flush()
    }
}

/// The scene file a record read from `record_file` was made from: its
/// header's path, which older records give relative to the folder they
/// were made in — tried beside the record first, then from here.
pub fn scene_of(header_scene: &Path, record_file: &Path) -> PathBuf {
    if header_scene.is_relative()
        && let Some(beside) = record_file.parent().map(|dir| dir.join(header_scene))
        && beside.is_file()
    {
        return beside;
    }
    header_scene.to_path_buf()
}

/// Replays the host's checks over every sample of `record` (a run of
/// `scene`), free bodies where the record has them, calling `each` with
/// the sample's index, the verifier just after checking it and each
/// robot's distance to the nearest obstacle or other robot; returns the
/// verifier, holding what it found over the whole run.
pub fn check_samples(
    record: &Record,
    scene: &Scene,
    meshes: &mut MeshCache,
    mut each: impl FnMut(usize, &Verifier, Vec<Option<f64>>),
) -> Result<Verifier, String> {
    let mut verifier = Verifier::new(scene, 0, meshes)?;
    let free: Vec<(usize, &str)> = scene
        .obstacles
        .iter()
        .enumerate()
        .filter(|(_, o)| o.free.is_some())
        .map(|(k, o)| (k, o.name.as_str()))
        .collect();
    for (k, sample) in record.samples.iter().enumerate() {
        for &(o, name) in &free {
            if let Some(pose) = sample.objects.get(name) {
                verifier.place_free_body(o, isometry(pose));
            }
        }
        let states: Vec<_> = sample
            .robots
            .iter()
            .zip(&scene.robots)
            .map(|(s, robot)| (s.base.map_or(robot.base, |b| isometry(&b)), s.q.clone()))
            .collect();
        let distances = verifier.check(scene, sample.t, &states);
        verifier.observe_balance(scene, sample.t, &states);
        each(k, &verifier, distances);
    }
    Ok(verifier)
}

/// A record read back.
#[derive(Debug, Clone, PartialEq)]
pub struct Record {
    /// Its header.
    pub header: Header,
    /// Every complete sample, in time order.
    pub samples: Vec<Sample>,
    /// True when the file ended in a partial line (a run killed midway).
    pub truncated: bool,
}

/// Why a record cannot be read.
#[derive(Debug, thiserror::Error)]
pub enum RecordError {
    /// The file cannot be opened or read.
    #[error("cannot read {file}: {error}")]
    Read {
        /// The record file.
        file: PathBuf,
        /// The I/O error.
        error: std::io::Error,
    },
    /// A line is not what the format says.
    #[error("{file}:{line}: {message}")]
    Invalid {
        /// The record file.
        file: PathBuf,
        /// 1-based line.
        line: usize,
        /// What is wrong.
        message: String,
    },
}

impl Record {
    /// Reads `file`: the header and every complete sample line. A last
    /// line without its newline (the run was killed while writing it) is
    /// dropped and `truncated` set; any other bad line is an error naming
    /// it.
    pub fn read(file: &Path) -> Result<Self, RecordError> {
        let read_error = |error| RecordError::Read {
            file: file.to_path_buf(),
            error,
        };
        let reader = std::io::BufReader::new(std::fs::File::open(file).map_err(read_error)?);
        let invalid = |line: usize, message: String| RecordError::Invalid {
            file: file.to_path_buf(),
            line,
            message,
        };
        let mut header: Option<Header> = None;
        let mut samples = Vec::new();
        let mut truncated = false;
        let mut lines = reader.split(b'\n').enumerate().peekable();
        while let Some((index, line)) = lines.next() {
            let line = line.map_err(read_error)?;
            let number = index + 1;
            let last = lines.peek().is_none();
            let text = String::from_utf8_lossy(&line);
            if text.trim().is_empty() {
                continue;
            }
            match &header {
                None => {
                    let h: Header = serde_json::from_str(&text)
                        .map_err(|e| invalid(number, format!("not a Gantry record header: {e}")))?;
                    if h.format != "gantry-record" || h.version != 1 {
                        return Err(invalid(
                            number,
                            format!(
                                "format `{}` version {}; this reader knows gantry-record 1",
                                h.format, h.version
                            ),
                        ));
                    }
                    header = Some(h);
                }
                Some(h) => match serde_json::from_str::<Sample>(&text) {
                    Ok(sample) => {
                        if sample.robots.len() != h.robots.len() {
                            return Err(invalid(
                                number,
                                format!(
                                    "{} robots, the header has {}",
                                    sample.robots.len(),
                                    h.robots.len()
                                ),
                            ));
                        }
                        samples.push(sample);
                    }
                    // The partial line of a killed run.
                    Err(_) if last && !ends_with_newline(file) => truncated = true,
                    Err(e) => return Err(invalid(number, format!("not a sample: {e}"))),
                },
            }
        }
        let header = header.ok_or_else(|| invalid(1, "empty: no header".to_owned()))?;
        Ok(Record {
            header,
            samples,
            truncated,
        })
    }
}

/// Whether the file's last byte is a newline.
fn ends_with_newline(file: &Path) -> bool {
    use std::io::{Read, Seek, SeekFrom};
    let Ok(mut f) = std::fs::File::open(file) else {
        return false;
    };
    let mut last = [0u8];
    f.seek(SeekFrom::End(-1)).is_ok() && f.read_exact(&mut last).is_ok() && last[0] == b'\n'
}

/// The columnar form of a record (`gantry replay RECORD --json FILE`).
#[derive(Debug, Serialize)]
pub struct Columns<'a> {
    /// The record's header.
    pub header: &'a Header,
    /// Sample times, s.
    pub time: Vec<f64>,
    /// Per robot: name, joint names and per-joint series.
    pub robots: Vec<RobotColumns>,
    /// Per moving object: its pose series.
    pub objects: BTreeMap<String, Vec<PoseArray>>,
    /// Per graph stream: (time, value) pairs.
    pub graphs: BTreeMap<String, Vec<[f64; 2]>>,
}

/// One robot's columns.
#[derive(Debug, Serialize)]
pub struct RobotColumns {
    /// Scene name.
    pub name: String,
    /// Joint names.
    pub joints: Vec<String>,
    /// `positions[j][k]`: joint j at sample k.
    pub positions: Vec<Vec<f64>>,
    /// `velocities[j][k]`.
    pub velocities: Vec<Vec<f64>>,
    /// `efforts[j][k]`.
    pub efforts: Vec<Vec<f64>>,
}

impl Record {
    /// The record as columns.
    pub fn columns(&self) -> Columns<'_> {
        let series = |r: usize, j: usize, pick: fn(&RobotSample) -> &Vec<f64>| {
            self.samples
                .iter()
                .map(|s| pick(&s.robots[r]).get(j).copied().unwrap_or(f64::NAN))
                .collect()
        };
        let robots = self
            .header
            .robots
            .iter()
            .enumerate()
            .map(|(r, robot)| RobotColumns {
                name: robot.name.clone(),
                joints: robot.joints.clone(),
                positions: (0..robot.joints.len())
                    .map(|j| series(r, j, |s| &s.q))
                    .collect(),
                velocities: (0..robot.joints.len())
                    .map(|j| series(r, j, |s| &s.v))
                    .collect(),
                efforts: (0..robot.joints.len())
                    .map(|j| series(r, j, |s| &s.effort))
                    .collect(),
            })
            .collect();
        let mut objects: BTreeMap<String, Vec<PoseArray>> = BTreeMap::new();
        let mut graphs: BTreeMap<String, Vec<[f64; 2]>> = BTreeMap::new();
        for sample in &self.samples {
            for (name, pose) in &sample.objects {
                objects.entry(name.clone()).or_default().push(*pose);
            }
            for (name, value) in &sample.graphs {
                graphs
                    .entry(name.clone())
                    .or_default()
                    .push([sample.t, *value]);
            }
        }
        Columns {
            header: &self.header,
            time: self.samples.iter().map(|s| s.t).collect(),
            robots,
            objects,
            graphs,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const HEADER: &str = r#"{"format":"gantry-record","version":1,"scene":"s.toml","dt":0.5,"seed":0,"gravity":[0,0,-9.81],"robots":[{"name":"arm","urdf":"a.urdf","joints":["j"],"base":[0,0,0,0,0,0,1],"floating_base":false}],"objects":[]}"#;

    fn write(name: &str, text: &str) -> PathBuf {
        let file =
            std::env::temp_dir().join(format!("gantry-record-{name}-{}", std::process::id()));
        std::fs::write(&file, text).unwrap();
        file
    }

    fn sample(t: f64) -> String {
        format!(r#"{{"t":{t},"robots":[{{"q":[{t}],"v":[0],"effort":[0]}}]}}"#)
    }

    #[test]
    fn a_cut_off_last_line_is_left_out_and_reported() {
        let full = format!("{HEADER}\n{}\n{}\n", sample(0.0), sample(0.5));
        let cut = format!("{full}{}", &sample(1.0)[..20]);
        let record = Record::read(&write("cut", &cut)).unwrap();
        assert_eq!(record.samples.len(), 2);
        assert!(record.truncated);
        assert_eq!(record.samples[1].robots[0].q, vec![0.5]);
        let whole = Record::read(&write("whole", &full)).unwrap();
        assert!(!whole.truncated && whole.samples.len() == 2);
    }

    #[test]
    fn a_bad_line_in_the_middle_is_an_error_naming_it() {
        let text = format!("{HEADER}\n{}\nnot json\n{}\n", sample(0.0), sample(0.5));
        let error = Record::read(&write("bad", &text)).unwrap_err().to_string();
        assert!(error.contains(":3: not a sample"), "{error}");
        let wrong = format!("{HEADER}\n{}\n", r#"{"t":0,"robots":[]}"#);
        let error = Record::read(&write("count", &wrong))
            .unwrap_err()
            .to_string();
        assert!(error.contains(":2: 0 robots, the header has 1"), "{error}");
        let error = Record::read(&write("empty", "")).unwrap_err().to_string();
        assert!(error.contains("no header"), "{error}");
    }
}
