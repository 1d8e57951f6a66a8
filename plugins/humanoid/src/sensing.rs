//! Sensor-based planning (Ferrari, Cognetti, Oriolo, Humanoids 2019): the
//! head-mounted depth camera's images integrated into an occupancy map,
//! localised by the robot's known pose, and the robot checked against the
//! map as it is at call time.
//!
//! The robot is held by the host's collision spheres ([`Host::collision_spheres`]);
//! a configuration is clear of the map when no sphere reaches a cell the
//! map does not hold free — unknown counts as blocking for plans, as
//! passable for the walking guide. The camera's view of the robot's own
//! body is not taken for obstacles, and a cylinder round the standing
//! robot, as high as the map, is known free at the start (the camera
//! cannot see its own feet, nor over its head).

use gantry_planning_kit::occupancy::{OccupancyGrid, Pinhole, Unknown, own_body};
use gantry_plugin_api::prelude::nalgebra::{Isometry3, Vector3};
use gantry_plugin_api::prelude::*;

/// Cells that may hold part of the robot's own body besides the spheres:
/// a surface point this close to a sphere is the robot's, m.
const SELF_PAD: f64 = 0.03;

/// Where and how finely the map is kept, and how the camera feeds it.
#[derive(Debug, Clone)]
pub struct MapSettings {
    /// The depth camera sensor.
    pub camera: String,
    /// Time between images, s.
    pub period: f64,
    /// Depth beyond which the camera is not trusted, m.
    pub range: f64,
    /// The map's lowest corner (its floor: the ground below is known flat), m.
    pub min: Vector3<f64>,
    /// The map's highest corner, m.
    pub max: Vector3<f64>,
    /// Cell edge, m.
    pub resolution: f64,
    /// Radius of the cylinder round the robot known free at the start, m.
    pub start_free: f64,
}

/// Figures of the mapping, for the report.
#[derive(Debug, Clone, Default)]
pub struct MappingStats {
    /// Images integrated.
    pub images: u64,
    /// Wall-clock time of each integration, s.
    pub seconds: Vec<f64>,
}

/// The camera, the map and the robot's spheres.
pub struct Sensing {
    settings: MapSettings,
    camera: Pinhole,
    map: OccupancyGrid,
    depth: Vec<f32>,
    spheres: Vec<f64>,
    /// Figures for the report.
    pub stats: MappingStats,
}

impl Sensing {
    /// The map for the robot standing at `q`, with the start's free
    /// cylinder marked; errors when the camera is missing or not a
    /// perspective one.
    pub fn new(
        host: &mut Host<'_, '_>,
        settings: MapSettings,
        q: &[f64],
    ) -> Result<Self, PluginError> {
        let camera = host.depth_camera(&settings.camera)?;
        if camera.fov_y <= 0.0 {
            return Err(PluginError::new(format!(
                "camera `{}` is orthographic: mapping needs a perspective depth camera",
                settings.camera
            )));
        }
        if (0..3).any(|a| settings.max[a] <= settings.min[a]) {
            return Err(PluginError::new(format!(
                "`map_max` {:?} must lie above `map_min` {:?} on every axis",
                settings.max.as_slice(),
                settings.min.as_slice()
            )));
        }
        let mut map = OccupancyGrid::new(settings.min, settings.max, settings.resolution);
        let (x, y, r) = (q[0], q[1], settings.start_free);
        map.set_free_where(|p| (p.x - x).hypot(p.y - y) <= r);
        Ok(Sensing {
            camera: Pinhole {
                width: camera.width,
                height: camera.height,
                fov_y: camera.fov_y,
            },
            settings: MapSettings {
                range: settings.range.min(camera.far),
                ..settings
            },
            map,
            depth: Vec::new(),
            spheres: Vec::new(),
            stats: MappingStats::default(),
        })
    }

    /// Time between images, s.
    pub fn period(&self) -> f64 {
        self.settings.period
    }

    /// Takes an image with the robot at `q` (its state now) and integrates
    /// it; returns the camera pose it was taken from.
    pub fn observe(
        &mut self,
        host: &mut Host<'_, '_>,
        robot: RobotId,
        q: &[f64],
    ) -> Result<Isometry3<f64>, PluginError> {
        let camera = host.depth_camera(&self.settings.camera)?;
        host.depth_image(&self.settings.camera, &mut self.depth)?;
        host.collision_spheres(robot, q, &mut self.spheres)?;
        let own = own_body(&self.spheres, SELF_PAD);
        let started = std::time::Instant::now();
        self.map.integrate(
            &self.camera,
            &camera.pose,
            &self.depth,
            self.settings.range,
            |p| !own(p),
        );
        self.stats.seconds.push(started.elapsed().as_secs_f64());
        self.stats.images += 1;
        Ok(camera.pose)
    }

    /// How far the robot at `q` is from the nearest cell the map does not
    /// hold free (unknown ones as `unknown` says), looking no further than
    /// `cap`, m.
    pub fn clearance(
        &mut self,
        host: &mut Host<'_, '_>,
        robot: RobotId,
        q: &[f64],
        unknown: Unknown,
        cap: f64,
    ) -> Result<f64, PluginError> {
        host.collision_spheres(robot, q, &mut self.spheres)?;
        let mut least = cap;
        for s in self.spheres.chunks(4) {
            let centre = Vector3::new(s[0], s[1], s[2]);
            least = least.min(self.map.clearance(&centre, s[3], least, unknown));
            if least <= 0.0 {
                break;
            }
        }
        Ok(least)
    }

    /// The camera's frustum out to the range, as line segments from pose
    /// `pose`: four edges from the centre and the far rectangle.
    pub fn frustum(&self, pose: &Isometry3<f64>) -> Vec<(Vector3<f64>, Vector3<f64>)> {
        self.camera.frustum(pose, self.settings.range)
    }

    /// The map's occupied space as voxels of `block` cells a side (one
    /// where any of its cells is occupied): their centres and edge.
    pub fn occupied_voxels(&self, block: usize) -> (Vec<Vector3<f64>>, f64) {
        let edge = self.map.resolution() * block as f64;
        let min = self.settings.min;
        let mut voxels = std::collections::BTreeSet::new();
        for p in self.map.occupied() {
            voxels.insert([0, 1, 2].map(|a| ((p[a] - min[a]) / edge).floor() as i64));
        }
        let centres = voxels
            .into_iter()
            .map(|k| {
                min + Vector3::new(k[0] as f64 + 0.5, k[1] as f64 + 0.5, k[2] as f64 + 0.5) * edge
            })
            .collect();
        (centres, edge)
    }
}
