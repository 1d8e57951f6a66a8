//! Proximity sensors (V-REP's): the nearest surface within a detection
//! volume along the sensor frame's +z — a ray, a cone or a pyramid, swept
//! by a fan of rays (so a thin object between two rays of a wide volume
//! can be missed; more `rays`, finer fan).

use nalgebra::{Isometry3, Point3, Vector3};

use super::raycast::{RayScene, bounding_radius, f32s, intersect};
use crate::scene::sensors::{ProximitySensor, Volume};

/// What a proximity sensor sees.
#[derive(Debug, Clone, PartialEq)]
pub struct Detection {
    /// Distance from the sensor origin to the detected point, m.
    pub distance: f64,
    /// The detected point, world frame.
    pub point: Vector3<f64>,
    /// The detected object: `robot/link` or the obstacle's name.
    pub object: String,
}

impl ProximitySensor {
    /// Unit ray directions of the fan, sensor frame.
    pub fn directions(&self) -> Vec<Vector3<f64>> {
        let n = self.rays.max(2);
        match self.volume {
            Volume::Ray => vec![Vector3::z()],
            Volume::Cone { half_angle } => {
                let mut out = vec![Vector3::z()];
                for ring in 1..=n {
                    let polar = half_angle * ring as f64 / n as f64;
                    let around = (4 * ring).max(4);
                    for k in 0..around {
                        let azimuth = std::f64::consts::TAU * k as f64 / around as f64;
                        out.push(Vector3::new(
                            polar.sin() * azimuth.cos(),
                            polar.sin() * azimuth.sin(),
                            polar.cos(),
                        ));
                    }
                }
                out
            }
            Volume::Pyramid { half_x, half_y } => {
                let mut out = Vec::with_capacity(n * n);
                for i in 0..n {
                    for j in 0..n {
                        let x = (half_x.tan()) * (2.0 * i as f64 / (n - 1) as f64 - 1.0);
                        let y = (half_y.tan()) * (2.0 * j as f64 / (n - 1) as f64 - 1.0);
                        out.push(Vector3::new(x, y, 1.0).normalize());
                    }
                }
                out
            }
        }
    }

    /// The nearest surface of `scene` within the volume of the sensor at
    /// `pose`, if any.
    pub fn detect(&self, pose: &Isometry3<f64>, scene: &RayScene) -> Option<Detection> {
        let origin = pose.translation.vector;
        let rays: Vec<Vector3<f64>> = self
            .directions()
            .iter()
            .map(|d| pose.rotation * d)
            .collect();
        let mut best: Option<(f64, usize, Vector3<f64>)> = None;
        for shape in &scene.shapes {
            // Skip shapes whose bounding sphere is out of range.
            let centre = shape.pose.translation.vector;
            let reach = f64::from(bounding_radius(&shape.target));
            if (centre - origin).norm() - reach > self.range {
                continue;
            }
            let local = shape.pose.inverse();
            let o = f32s(&(local * Point3::from(origin)).coords);
            for d in &rays {
                let limit = best.map_or(self.range, |b| b.0);
                if let Some(t) =
                    intersect(&shape.target, o, f32s(&(local.rotation * d)), limit as f32)
                {
                    let t = f64::from(t);
                    if best.is_none_or(|b| t < b.0) {
                        best = Some((t, shape.owner, origin + d * t));
                    }
                }
            }
        }
        best.map(|(distance, owner, point)| Detection {
            distance,
            point,
            object: scene.owners[owner].clone(),
        })
    }
}
