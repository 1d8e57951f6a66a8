//! Example Gantry plugin: drives every joint of its robots along a sine
//! around the joint's initial position, kept inside the joint's limits.
//!
//! This file is the template `gantry new-plugin NAME` copies: it shows every
//! lifecycle message, declared parameters, host calls and the report.

use gantry_plugin_api::prelude::*;

/// The name scenes use to pick this plugin (`plugin = "sine"`).
const PLUGIN_NAME: &str = "sine";

/// One robot this instance drives, with buffers reused at every step.
struct Driven {
    robot: RobotId,
    /// Joint positions at the start of the simulation: the sine's centres.
    centre: Vec<f64>,
    /// Largest amplitude per joint that keeps the sine inside the limits.
    reach: Vec<f64>,
    /// Target buffer, refilled at every step (no allocation while stepping).
    targets: Vec<f64>,
}

/// The plugin's state: its parameters and the robots it drives.
pub struct SinePlugin {
    amplitude: f64,
    frequency: f64,
    phase_step: f64,
    driven: Vec<Driven>,
    steps: u64,
    peak_excursion: f64,
}

impl Plugin for SinePlugin {
    fn manifest() -> Manifest {
        Manifest::new(PLUGIN_NAME)
            .description(
                "Moves every joint of its robots along a sine around its initial position.",
            )
            .number(
                "amplitude",
                "sine amplitude in rad (or m for prismatic joints)",
                0.3,
                0.0,
                10.0,
            )
            .number("frequency", "sine frequency in Hz", 0.5, 0.0, 100.0)
            .number(
                "phase_step",
                "phase added per joint index, in rad",
                0.5,
                -10.0,
                10.0,
            )
    }

    fn create(context: &CreateContext) -> Result<Self, PluginError> {
        let params = &context.parameters;
        Ok(SinePlugin {
            amplitude: params.number("amplitude")?,
            frequency: params.number("frequency")?,
            phase_step: params.number("phase_step")?,
            driven: Vec::new(),
            steps: 0,
            peak_excursion: 0.0,
        })
    }

    fn scene_loaded(&mut self, host: &mut Host<'_, '_>) -> Result<(), PluginError> {
        for robot in host.robots() {
            let limits = host.joint_limits(robot)?;
            let mut centre = vec![0.0; limits.len()];
            host.joint_positions(robot, &mut centre)?;
            let reach = centre
                .iter()
                .zip(&limits)
                .map(|(q, l)| (q - l.lower).min(l.upper - q).max(0.0))
                .collect();
            info!(
                "{} drives `{}` ({} joints)",
                PLUGIN_NAME,
                host.robot_name(robot)?,
                limits.len()
            );
            self.driven.push(Driven {
                robot,
                targets: centre.clone(),
                centre,
                reach,
            });
        }
        Ok(())
    }

    fn step(&mut self, host: &mut Host<'_, '_>) -> Result<(), PluginError> {
        let t = host.time() + host.dt();
        let omega = std::f64::consts::TAU * self.frequency;
        for d in &mut self.driven {
            for (i, target) in d.targets.iter_mut().enumerate() {
                let a = self.amplitude.min(d.reach[i]);
                let offset = a * (omega * t + self.phase_step * i as f64).sin();
                *target = d.centre[i] + offset;
                self.peak_excursion = self.peak_excursion.max(offset.abs());
            }
            host.set_joint_targets(d.robot, &d.targets)?;
        }
        self.steps += 1;
        Ok(())
    }

    fn end(&mut self, _host: &mut Host<'_, '_>) -> Result<Report, PluginError> {
        let mut report = Report::new();
        report.insert("steps".into(), json!(self.steps));
        report.insert("robots".into(), json!(self.driven.len()));
        report.insert("peak_excursion".into(), json!(self.peak_excursion));
        Ok(report)
    }
}

export_plugin!(SinePlugin);
