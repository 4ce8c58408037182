//! The time step Rapier will take this frame, read the way bevy_rapier's `step_simulation`
//! computes it, so that the muscles advance by the same `dt` as the bodies they pull.

use bevy_rapier2d::plugin::TimestepMode;
use rapier_muscles::rapier::dynamics::IntegrationParameters;

/// What this frame's physics step will do: `pipeline_steps` calls of Rapier's pipeline, each
/// over `dt_secs`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct FrameSteps {
    /// The `dt` of each pipeline step, s.
    pub dt_secs: f32,
    /// How many pipeline steps the frame takes (0: Rapier does not step this frame).
    pub pipeline_steps: usize,
}

impl FrameSteps {
    /// The parameters the muscles step with once before this frame's `pipeline_steps` steps of
    /// `pipeline`: one step of their whole time in all of their solver substeps. The motors and
    /// forces the muscles write hold over the whole frame, so their implicit spring and their
    /// tension's time step must span it (planned for one pipeline step of four, an impulse arm
    /// falls to its joint limit; `tests/arm.rs`).
    pub fn muscle_step(self, pipeline: &IntegrationParameters) -> IntegrationParameters {
        let steps = self.pipeline_steps.max(1);
        IntegrationParameters {
            dt: self.dt_secs * steps as f32,
            num_solver_iterations: pipeline.num_solver_iterations * steps,
            ..*pipeline
        }
    }
}

/// The steps bevy_rapier takes this frame for `mode`, given the frame's `delta_secs` and the
/// interpolated mode's lag (`SimulationToRenderTime::diff` before the step).
pub fn frame_steps(mode: TimestepMode, delta_secs: f32, lag_secs: f32) -> FrameSteps {
    match mode {
        TimestepMode::Fixed { dt, substeps } => FrameSteps {
            dt_secs: dt / substeps as f32,
            pipeline_steps: substeps,
        },
        TimestepMode::Variable {
            max_dt,
            time_scale,
            substeps,
        } => FrameSteps {
            dt_secs: (delta_secs * time_scale).min(max_dt) / substeps as f32,
            pipeline_steps: substeps,
        },
        TimestepMode::Interpolated {
            dt,
            time_scale,
            substeps,
        } => {
            // bevy_rapier's loop, counted: one round of substeps per `dt` of lag.
            let mut diff = lag_secs + delta_secs;
            let mut rounds = 0;
            while diff > 0.0 && dt > 0.0 {
                diff -= dt;
                rounds += 1;
            }
            FrameSteps {
                dt_secs: dt / substeps as f32 * time_scale,
                pipeline_steps: rounds * substeps,
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn fixed_and_variable_modes_split_the_frame_into_substeps() {
        let fixed = frame_steps(
            TimestepMode::Fixed {
                dt: 0.02,
                substeps: 4,
            },
            0.5,
            0.0,
        );
        assert_eq!(
            fixed,
            FrameSteps {
                dt_secs: 0.005,
                pipeline_steps: 4
            }
        );
        let mode = TimestepMode::Variable {
            max_dt: 1.0 / 60.0,
            time_scale: 0.5,
            substeps: 1,
        };
        assert_eq!(frame_steps(mode, 0.01, 0.0).dt_secs, 0.005);
        // A long frame is cut to max_dt.
        assert_eq!(frame_steps(mode, 1.0, 0.0).dt_secs, 1.0 / 60.0);
    }

    #[test]
    fn the_interpolated_mode_steps_once_per_dt_of_lag() {
        let mode = TimestepMode::Interpolated {
            dt: 0.01,
            time_scale: 1.0,
            substeps: 2,
        };
        // 25 ms of lag: three rounds (the last one runs ahead of the render time).
        assert_eq!(frame_steps(mode, 0.015, 0.01).pipeline_steps, 6);
        // Ahead of the render time by more than this frame: no step.
        assert_eq!(frame_steps(mode, 0.004, -0.005).pipeline_steps, 0);
    }

    #[test]
    fn the_muscles_step_over_the_whole_frame_in_all_its_substeps() {
        let pipeline = IntegrationParameters {
            num_solver_iterations: 4,
            length_unit: 0.5,
            ..IntegrationParameters::default()
        };
        let frame = FrameSteps {
            dt_secs: 0.005,
            pipeline_steps: 3,
        };
        let muscles = frame.muscle_step(&pipeline);
        assert_eq!((muscles.dt, muscles.num_solver_iterations), (0.015, 12));
        // The rest is the pipeline's own.
        assert_eq!(muscles.length_unit, 0.5);
    }
}
