//! Gymnasium's `Pendulum-v1`, ported step for step: the classic swing-up task used to check that
//! the continuous-control learners work before they meet the building.
//!
//! Dynamics (Gymnasium `classic_control/pendulum.py`): g = 10, m = 1, l = 1, dt = 0.05,
//! θ̇' = clip(θ̇ + (3g/(2l)·sin θ + 3/(m l²)·u)·dt, ±8), θ' = θ + θ̇'·dt, torque u clipped to ±2,
//! reward −(norm(θ)² + 0.1·θ̇² + 0.001·u²) computed on the state before the step, observation
//! (cos θ, sin θ, θ̇), start θ ~ U[−π, π], θ̇ ~ U[−1, 1], episodes truncated after 200 steps.

use super::{Bounds, Environment, Step};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use std::f64::consts::PI;

/// Gravity, m/s².
pub const GRAVITY: f64 = 10.0;
/// Pendulum mass, kg.
pub const MASS: f64 = 1.0;
/// Pendulum length, m.
pub const LENGTH: f64 = 1.0;
/// Integration step, s.
pub const DT: f64 = 0.05;
/// Angular speed limit, rad/s.
pub const MAX_SPEED: f64 = 8.0;
/// Torque limit, N·m.
pub const MAX_TORQUE: f64 = 2.0;
/// Steps per episode (Gymnasium's `TimeLimit`).
pub const MAX_EPISODE_STEPS: usize = 200;

/// Wraps an angle into [−π, π), as Gymnasium's `angle_normalize`.
pub fn angle_normalize(x: f64) -> f64 {
    (x + PI).rem_euclid(2.0 * PI) - PI
}

/// The pendulum swing-up environment.
#[derive(Debug, Clone)]
pub struct Pendulum {
    theta_rad: f64,
    theta_dot_rad_s: f64,
    steps: usize,
    rng: ChaCha8Rng,
}

impl Pendulum {
    /// A pendulum whose start states come from a seeded generator.
    pub fn new(seed: u64) -> Self {
        Self {
            theta_rad: 0.0,
            theta_dot_rad_s: 0.0,
            steps: 0,
            rng: ChaCha8Rng::seed_from_u64(seed),
        }
    }

    /// Puts the pendulum into a given state (tests, demonstrations).
    pub fn set_state(&mut self, theta_rad: f64, theta_dot_rad_s: f64) {
        self.theta_rad = theta_rad;
        self.theta_dot_rad_s = theta_dot_rad_s;
        self.steps = 0;
    }

    /// The current (θ, θ̇).
    pub fn state(&self) -> (f64, f64) {
        (self.theta_rad, self.theta_dot_rad_s)
    }

    fn observation(&self) -> Vec<f32> {
        vec![
            self.theta_rad.cos() as f32,
            self.theta_rad.sin() as f32,
            self.theta_dot_rad_s as f32,
        ]
    }
}

impl Environment for Pendulum {
    fn observation_bounds(&self) -> Bounds {
        Bounds::new(
            vec![-1.0, -1.0, -MAX_SPEED as f32],
            vec![1.0, 1.0, MAX_SPEED as f32],
        )
    }

    fn action_bounds(&self) -> Bounds {
        Bounds::new(vec![-MAX_TORQUE as f32], vec![MAX_TORQUE as f32])
    }

    fn reset(&mut self) -> Vec<f32> {
        self.theta_rad = self.rng.random_range(-PI..PI);
        self.theta_dot_rad_s = self.rng.random_range(-1.0..1.0);
        self.steps = 0;
        self.observation()
    }

    fn step(&mut self, action: &[f32]) -> Step {
        let u = f64::from(action[0]).clamp(-MAX_TORQUE, MAX_TORQUE);
        let (th, thdot) = (self.theta_rad, self.theta_dot_rad_s);
        let cost = angle_normalize(th).powi(2) + 0.1 * thdot * thdot + 0.001 * u * u;
        let new_thdot = (thdot
            + (3.0 * GRAVITY / (2.0 * LENGTH) * th.sin() + 3.0 / (MASS * LENGTH * LENGTH) * u) * DT)
            .clamp(-MAX_SPEED, MAX_SPEED);
        self.theta_rad = th + new_thdot * DT;
        self.theta_dot_rad_s = new_thdot;
        self.steps += 1;
        Step {
            observation: self.observation(),
            reward: -cost as f32,
            terminal: false,
            truncated: self.steps >= MAX_EPISODE_STEPS,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn one_step_matches_gymnasium_formulas() {
        let mut env = Pendulum::new(0);
        env.set_state(1.0, 0.5);
        let step = env.step(&[1.5]);
        let cost = 1.0 + 0.1 * 0.25 + 0.001 * 2.25;
        let thdot = 0.5 + (15.0 * 1.0f64.sin() + 3.0 * 1.5) * 0.05;
        let th = 1.0 + thdot * 0.05;
        assert!((f64::from(step.reward) + cost).abs() < 1e-6);
        let (t, td) = env.state();
        assert!((t - th).abs() < 1e-12 && (td - thdot).abs() < 1e-12);
        assert!((f64::from(step.observation[0]) - th.cos()).abs() < 1e-6);
    }

    #[test]
    fn torque_and_speed_are_clipped_and_episode_truncates() {
        let mut env = Pendulum::new(1);
        env.set_state(3.0, 7.9);
        let step = env.step(&[100.0]);
        assert_eq!(env.state().1, MAX_SPEED);
        // cost uses the clipped torque.
        let expect = angle_normalize(3.0).powi(2) + 0.1 * 7.9 * 7.9 + 0.001 * 4.0;
        assert!((f64::from(step.reward) + expect).abs() < 1e-4);
        env.reset();
        let mut steps = 0;
        loop {
            steps += 1;
            if env.step(&[0.0]).done() {
                break;
            }
        }
        assert_eq!(steps, MAX_EPISODE_STEPS);
    }

    #[test]
    fn angle_normalize_wraps() {
        assert!((angle_normalize(3.0 * PI) + PI).abs() < 1e-12);
        assert!((angle_normalize(0.5) - 0.5).abs() < 1e-12);
    }
}
