//! Example Gantry plugin: drives every joint of its robots along a sine
//! around the joint's initial position, kept inside the joint's limits.
//!
//! This file is the template `gantry new-plugin NAME` copies: it shows every
//! lifecycle message, typed settings (one struct declares the parameters and
//! holds their values), host calls and a typed report.

use gantry_plugin_api::prelude::*;

/// The name scenes use to pick this plugin (`plugin = "sine"`).
const PLUGIN_NAME: &str = "sine";

settings! {
    /// What a `sine` controller is tuned by: each field is a parameter of
    /// the scene's `[controller.parameters]`, with this doc, default and range.
    pub struct SineSettings {
        /// Amplitude of the sines in rad (or m for prismatic joints).
        amplitude: f64 = 0.3, range(0.0, 10.0);
        /// Frequency of the sines in Hz.
        frequency: f64 = 0.5, range(0.0, 100.0);
        /// Phase added per joint index, in rad.
        phase_step: f64 = 0.5, range(-10.0, 10.0);
        /// Seconds over which the amplitude grows smoothly from zero, so
        /// the targets start where the joints are (no jump for the motors
        /// to chase at t = 0).
        ramp: f64 = 0.5, range(0.0, 60.0);
    }
}

/// What a `sine` controller reports at the end of the run.
#[derive(serde::Serialize)]
struct SineReport {
    /// Steps driven.
    steps: u64,
    /// Robots driven.
    robots: usize,
    /// Largest offset from a joint's centre, rad or m.
    peak_excursion: f64,
}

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

/// The plugin's state: its settings and the robots it drives.
pub struct SinePlugin {
    settings: SineSettings,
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
            .settings::<SineSettings>()
    }

    fn create(context: &CreateContext) -> Result<Self, PluginError> {
        Ok(SinePlugin {
            settings: context.settings()?,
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
        let SineSettings {
            amplitude,
            frequency,
            phase_step,
            ramp,
        } = self.settings;
        let omega = std::f64::consts::TAU * frequency;
        let grown = if ramp > 0.0 { (t / ramp).min(1.0) } else { 1.0 };
        let envelope = grown * grown * (3.0 - 2.0 * grown);
        for d in &mut self.driven {
            for (i, target) in d.targets.iter_mut().enumerate() {
                let a = amplitude.min(d.reach[i]) * envelope;
                let offset = a * (omega * t + phase_step * i as f64).sin();
                *target = d.centre[i] + offset;
                self.peak_excursion = self.peak_excursion.max(offset.abs());
            }
            host.set_joint_targets(d.robot, &d.targets)?;
        }
        self.steps += 1;
        Ok(())
    }

    fn end(&mut self, _host: &mut Host<'_, '_>) -> Result<Report, PluginError> {
        report(&SineReport {
            steps: self.steps,
            robots: self.driven.len(),
            peak_excursion: self.peak_excursion,
        })
    }
}

export_plugin!(SinePlugin);
