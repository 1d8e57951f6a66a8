//! Sensor readouts: depth images and point clouds, proximity detections,
//! force/torque and the contact forces of robots under physics, of the
//! world as it is now.

use nalgebra::{Isometry3, Vector3};

use gantry_plugin_api::abi::RobotId;

use super::{Error, World};
use crate::kinematics::Workspace;
use crate::physics::Physics;
use crate::sensors::raycast::RayScene;
use crate::sensors::{DepthCamera, DepthImage, Detection, SensorKind};

impl World {
    /// The sensor named `name`, by index.
    fn sensor(&self, name: &str) -> Result<usize, Error> {
        self.scene
            .sensors
            .iter()
            .position(|s| s.name == name)
            .ok_or_else(|| {
                let known: Vec<&str> = self.scene.sensors.iter().map(|s| s.name.as_str()).collect();
                Error::UnknownObject(format!(
                    "no sensor `{name}`; the scene's sensors: [{}]",
                    known.join(", ")
                ))
            })
    }

    /// The world pose of sensor `k` now.
    pub fn sensor_pose(&mut self, k: usize) -> Isometry3<f64> {
        let mount = self.scene.sensors[k].mount;
        match mount.link {
            None => mount.offset,
            Some((r, b)) => {
                let robot = &self.scene.robots[r];
                let ws = &mut self.kinematics[r].workspace;
                // Sizes match by construction (the state is the model's).
                let _ = ws.forward(
                    &robot.model,
                    &self.robots[r].base,
                    &self.robots[r].positions,
                );
                ws.pose(b) * mount.offset
            }
        }
    }

    /// The shapes the sensors see now (built once per step).
    fn ray_scene(&mut self) -> Result<&RayScene, Error> {
        let fresh = matches!(&self.ray_scene, Some((step, _)) if *step == self.step);
        if !fresh {
            for (r, robot) in self.scene.robots.iter().enumerate() {
                let _ = self.kinematics[r].workspace.forward(
                    &robot.model,
                    &self.robots[r].base,
                    &self.robots[r].positions,
                );
            }
            let poses: Vec<Isometry3<f64>> = (0..self.scene.obstacles.len())
                .map(|k| self.obstacle_pose(k))
                .collect();
            let workspaces: Vec<&Workspace> =
                self.kinematics.iter().map(|k| &k.workspace).collect();
            let scene = RayScene::build(&self.scene, &workspaces, |k| poses[k], &mut self.meshes)
                .map_err(Error::InvalidValue)?;
            self.ray_scene = Some((self.step, scene));
        }
        Ok(&self.ray_scene.as_ref().expect("built above").1)
    }

    /// Depth camera `name` and its world pose now.
    pub fn depth_camera(&mut self, name: &str) -> Result<(DepthCamera, Isometry3<f64>), Error> {
        let k = self.sensor(name)?;
        let SensorKind::DepthCamera(camera) = self.scene.sensors[k].kind else {
            return Err(Error::InvalidValue(format!(
                "sensor `{name}` is not a depth camera"
            )));
        };
        Ok((camera, self.sensor_pose(k)))
    }

    /// Renders depth camera `name` into `out` (on every core); returns the
    /// camera and its world pose.
    pub fn depth_image(
        &mut self,
        name: &str,
        out: &mut DepthImage,
    ) -> Result<(DepthCamera, Isometry3<f64>), Error> {
        let (camera, pose) = self.depth_camera(name)?;
        let threads = std::thread::available_parallelism().map_or(1, usize::from);
        camera.render(&pose, self.ray_scene()?, threads, out);
        Ok((camera, pose))
    }

    /// What proximity sensor `name` detects now.
    pub fn proximity(&mut self, name: &str) -> Result<Option<Detection>, Error> {
        let k = self.sensor(name)?;
        let SensorKind::Proximity(sensor) = self.scene.sensors[k].kind else {
            return Err(Error::InvalidValue(format!(
                "sensor `{name}` is not a proximity sensor"
            )));
        };
        let pose = self.sensor_pose(k);
        Ok(sensor.detect(&pose, self.ray_scene()?))
    }

    /// What force/torque sensor `name` measures now: (force, torque about
    /// the sensor origin), in the sensor frame — the wrench the parent side
    /// of its link's joint exerts on the link, from the robot's inverse
    /// dynamics at its current positions, velocities and accelerations.
    pub fn force_torque(&mut self, name: &str) -> Result<(Vector3<f64>, Vector3<f64>), Error> {
        let k = self.sensor(name)?;
        let sensor = &self.scene.sensors[k];
        let (SensorKind::ForceTorque, Some((r, b))) = (sensor.kind, sensor.mount.link) else {
            return Err(Error::InvalidValue(format!(
                "sensor `{name}` is not a force/torque sensor"
            )));
        };
        let offset = sensor.mount.offset;
        let robot = &self.scene.robots[r];
        let state = &self.robots[r];
        let gravity = Vector3::from(self.scene.settings.gravity);
        let buffers = &mut self.kinematics[r];
        let n = robot.model.dof();
        let mut tau = vec![0.0; n];
        let ws = &mut buffers.workspace;
        ws.forward(&robot.model, &state.base, &state.positions)
            .and_then(|()| {
                ws.inverse_dynamics(
                    &robot.model,
                    &state.velocities,
                    &state.accelerations,
                    &gravity,
                    &mut tau,
                )
            })
            .map_err(|e| Error::size(&robot.name, &e))?;
        let (force, moment) = ws.joint_wrench(b);
        let link = ws.pose(b);
        let sensor_pose = link * offset;
        // About the sensor's origin, then in its axes.
        let arm = link.translation.vector - sensor_pose.translation.vector;
        let torque = moment + arm.cross(&force);
        let to_sensor = sensor_pose.rotation.inverse();
        Ok((to_sensor * force, to_sensor * torque))
    }

    /// The dynamics, with `physics = true`.
    pub fn physics(&self) -> Option<&Physics> {
        self.physics.as_ref()
    }

    /// The dynamics of `robot`, or an error naming it when it runs
    /// kinematically (its contacts carry no forces).
    fn dynamics_of(&self, robot: RobotId) -> Result<&Physics, Error> {
        let spec = self.scene_robot(robot)?;
        match &self.physics {
            Some(physics) if physics.is_dynamic(robot.0 as usize) => Ok(physics),
            _ => Err(Error::InvalidValue(format!(
                "robot `{}` runs kinematically: it has no contact forces (they need \
                 `physics = true` and the robot under dynamics)",
                spec.name
            ))),
        }
    }

    /// What the ground and obstacles exerted on link `body` of `robot`
    /// over the last step: (force, moment about the link frame's origin),
    /// world axes.
    pub fn contact_wrench(
        &mut self,
        robot: RobotId,
        body: usize,
    ) -> Result<(Vector3<f64>, Vector3<f64>), Error> {
        let r = robot.0 as usize;
        self.dynamics_of(robot)?;
        let (spec, state) = (&self.scene.robots[r], &self.robots[r]);
        let ws = &mut self.kinematics[r].workspace;
        ws.forward(&spec.model, &state.base, &state.positions)
            .map_err(|e| Error::size(&spec.name, &e))?;
        let origin = ws.frames[body].translation.vector;
        Ok(self.dynamics_of(robot)?.contact_wrench(r, body, &origin))
    }

    /// The centre of pressure of `robot`'s contacts over the last step (its
    /// measured ZMP), `None` when it is in the air.
    pub fn center_of_pressure(&self, robot: RobotId) -> Result<Option<Vector3<f64>>, Error> {
        Ok(self
            .dynamics_of(robot)?
            .center_of_pressure(robot.0 as usize))
    }

    /// The scene's pushes (`[[push]]`) on `robot` over the step being
    /// taken now: their total force and moment about the robot's centre of
    /// mass, world axes (zero when none acts).
    pub fn external_wrench(
        &mut self,
        robot: RobotId,
    ) -> Result<(Vector3<f64>, Vector3<f64>), Error> {
        let r = robot.0 as usize;
        self.scene_robot(robot)?;
        let spec = &self.scene.robots[r];
        let t = self.time();
        let mut wrench = (Vector3::zeros(), Vector3::zeros());
        let acts = |p: &&crate::scene::Push| p.robot == r && p.acts_at(t);
        // No kinematics for the steps no push acts over (most of them).
        if !self.scene.pushes.iter().any(|p| acts(&p)) {
            return Ok(wrench);
        }
        let state = &self.robots[r];
        let ws = &mut self.kinematics[r].workspace;
        ws.forward(&spec.model, &state.base, &state.positions)
            .map_err(|e| Error::size(&spec.name, &e))?;
        let (_, com) = ws.center_of_mass(&spec.model);
        for push in self.scene.pushes.iter().filter(acts) {
            let at = ws.frames[push.body] * nalgebra::Point3::from(push.point);
            wrench.0 += push.force;
            wrench.1 += (at.coords - com).cross(&push.force);
        }
        Ok(wrench)
    }
}
