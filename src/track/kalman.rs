//! A constant-velocity Kalman filter on the ground plane: state (x, y, vx, vy), metres.
use nalgebra::{Matrix2, Matrix2x4, Matrix4, Vector2, Vector4};
use serde::{Deserialize, Serialize};

/// H: a detection observes the position, not the velocity.
const OBSERVE: Matrix2x4<f64> = Matrix2x4::new(1.0, 0.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0);

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct GroundKalman {
    state: Vector4<f64>,
    covariance: Matrix4<f64>,
    /// Acceleration noise, m/s² (people turn and stop).
    accel_std: f64,
    /// Detection noise, metres.
    measure_std: f64,
}

impl GroundKalman {
    pub fn new(x: f64, y: f64, accel_std: f64, measure_std: f64) -> Self {
        // Position known to the detection noise; velocity unknown up to walking speed.
        let covariance = Matrix4::from_diagonal(&Vector4::new(
            measure_std.powi(2),
            measure_std.powi(2),
            2.0,
            2.0,
        ));
        Self {
            state: Vector4::new(x, y, 0.0, 0.0),
            covariance,
            accel_std,
            measure_std,
        }
    }

    pub fn position(&self) -> (f64, f64) {
        (self.state.x, self.state.y)
    }

    pub fn predict(&mut self, dt: f64) {
        let mut f = Matrix4::identity();
        f[(0, 2)] = dt;
        f[(1, 3)] = dt;
        // Discrete white-acceleration noise.
        let (q_pos, q_cross, q_vel) = (dt.powi(4) / 4.0, dt.powi(3) / 2.0, dt.powi(2));
        let a2 = self.accel_std.powi(2);
        let mut q = Matrix4::zeros();
        for axis in 0..2 {
            q[(axis, axis)] = q_pos * a2;
            q[(axis, axis + 2)] = q_cross * a2;
            q[(axis + 2, axis)] = q_cross * a2;
            q[(axis + 2, axis + 2)] = q_vel * a2;
        }
        self.state = f * self.state;
        self.covariance = f * self.covariance * f.transpose() + q;
    }

    /// The squared Mahalanobis distance of a detection at (x, y) from the predicted position:
    /// how many standard deviations of the innovation it is off, squared (χ², 2 degrees of
    /// freedom), so one gate suits a track the filter is sure of and one it is not. S⁻¹ is
    /// computed once, for every detection the returned function is asked about.
    pub fn mahalanobis_squared(&self) -> impl Fn(f64, f64) -> f64 + '_ {
        let s_inv = self.innovation_covariance_inverse();
        move |x, y| {
            let innovation = Vector2::new(x, y) - OBSERVE * self.state;
            (innovation.transpose() * s_inv * innovation).x
        }
    }

    pub fn update(&mut self, x: f64, y: f64) {
        let innovation = Vector2::new(x, y) - OBSERVE * self.state;
        let gain = self.covariance * OBSERVE.transpose() * self.innovation_covariance_inverse();
        self.state += gain * innovation;
        self.covariance = (Matrix4::identity() - gain * OBSERVE) * self.covariance;
    }

    /// S⁻¹, with S = HPHᵀ + R.
    fn innovation_covariance_inverse(&self) -> Matrix2<f64> {
        let r = Matrix2::identity() * self.measure_std.powi(2);
        let s = OBSERVE * self.covariance * OBSERVE.transpose() + r;
        s.try_inverse().expect("S = HPHᵀ + R is positive definite")
    }
}
