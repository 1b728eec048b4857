//! One solve's problem: the reference over the horizon, the cost of a
//! plan and its gradient by the exact adjoint of the RK4 step.

use super::{model, NmpcController, MAX_HORIZON};
use crate::control::baseline::attitude_feed_forward;
use crate::control::flight::FlatReference;
use model::{RigidBody, State};
use nalgebra::{Vector3, Vector4};

/// The reference over one horizon, sampled at `t + k h`, k = 0 … N.
#[derive(Debug, Clone, Copy)]
pub(super) struct Horizon {
    pub(super) p: [Vector3<f64>; MAX_HORIZON + 1],
    pub(super) v: [Vector3<f64>; MAX_HORIZON + 1],
    pub(super) b3: [Vector3<f64>; MAX_HORIZON + 1],
    pub(super) n: [Vector3<f64>; MAX_HORIZON + 1],
    pub(super) omega: Vector3<f64>,
    pub(super) z_ref: Vector4<f64>,
}

/// One solve's problem: model, reference, initial state, weights.
pub(super) struct Plan<'a> {
    pub(super) ctl: &'a NmpcController,
    pub(super) x0: State,
    pub(super) hz: &'a Horizon,
}

impl Plan<'_> {
    /// The stage cost ℓ at step k and its gradient in x.
    #[inline]
    fn stage(&self, k: usize, x: &State) -> (f64, State) {
        let s = &self.ctl.s;
        let hz = self.hz;
        let scale = if k == s.horizon { s.terminal } else { 1.0 };
        let mut g = State::zeros();
        let mut c = 0.0;
        let q = x.fixed_rows::<4>(6).into_owned();
        for i in 0..3 {
            let ep = x[i] - hz.p[k][i];
            let ev = x[3 + i] - hz.v[k][i];
            let ew = x[10 + i] - hz.omega[i];
            c += s.w_position[i] * ep * ep + s.w_velocity[i] * ev * ev + s.w_rate[i] * ew * ew;
            g[i] = 2.0 * s.w_position[i] * ep;
            g[3 + i] = 2.0 * s.w_velocity[i] * ev;
            g[10 + i] = 2.0 * s.w_rate[i] * ew;
        }
        let b3 = RigidBody::b3(&q);
        let eb = b3 - hz.b3[k];
        let hd = RigidBody::b1(&q).dot(&hz.n[k]);
        let over = (self.ctl.cos_tilt_max - b3[2]).max(0.0);
        c += s.w_tilt * eb.norm_squared() + s.w_heading * hd * hd + s.w_tilt_limit * over * over;
        let a3 = eb * (2.0 * s.w_tilt) - Vector3::new(0.0, 0.0, 2.0 * s.w_tilt_limit * over);
        let gq = model::b3_adjoint(&q, &a3)
            + model::b1_adjoint(&q, &(hz.n[k] * (2.0 * s.w_heading * hd)));
        g.fixed_rows_mut::<4>(6).copy_from(&gq);
        (scale * c, g * scale)
    }

    /// The rotor thrusts of step k of `z`.
    #[inline]
    fn thrusts(&self, z: &[f64], k: usize) -> Vector4<f64> {
        Vector4::new(z[4 * k], z[4 * k + 1], z[4 * k + 2], z[4 * k + 3]) * self.ctl.share
    }

    /// The input cost of step k.
    #[inline]
    fn input_cost(&self, z: &[f64], k: usize) -> f64 {
        let d = Vector4::new(z[4 * k], z[4 * k + 1], z[4 * k + 2], z[4 * k + 3]) - self.hz.z_ref;
        self.ctl.s.w_input * d.norm_squared()
    }

    /// The cost of the plan `z` (4N thrusts in hover shares).
    pub(super) fn cost(&self, z: &[f64]) -> f64 {
        let (m, h) = (&self.ctl.model, self.ctl.s.period);
        let mut x = self.x0;
        let mut c = 0.0;
        for k in 0..self.ctl.s.horizon {
            c += self.input_cost(z, k);
            x = m.step(&x, &self.thrusts(z, k), h);
            c += self.stage(k + 1, &x).0;
        }
        c
    }

    /// The predicted states x₀ … x_N of the plan `z`.
    pub(super) fn trajectory(&self, z: &[f64], xs: &mut [State; MAX_HORIZON + 1]) {
        let (m, h) = (&self.ctl.model, self.ctl.s.period);
        xs[0] = self.x0;
        for k in 0..self.ctl.s.horizon {
            xs[k + 1] = m.step(&xs[k], &self.thrusts(z, k), h);
        }
    }

    /// The gradient of [`cost`](Self::cost): a forward sweep, then the
    /// adjoint backwards.
    pub(super) fn gradient(&self, z: &[f64], grad: &mut [f64]) {
        let (m, h, n) = (&self.ctl.model, self.ctl.s.period, self.ctl.s.horizon);
        let mut xs = [State::zeros(); MAX_HORIZON + 1];
        self.trajectory(z, &mut xs);
        let mut lambda = self.stage(n, &xs[n]).1;
        for k in (0..n).rev() {
            let (gx, gf) = m.step_adjoint(&xs[k], &self.thrusts(z, k), h, &lambda);
            let d =
                Vector4::new(z[4 * k], z[4 * k + 1], z[4 * k + 2], z[4 * k + 3]) - self.hz.z_ref;
            let gz = gf * self.ctl.share + d * (2.0 * self.ctl.s.w_input);
            grad[4 * k..4 * k + 4].copy_from_slice(gz.as_slice());
            lambda = gx;
            if k > 0 {
                lambda += self.stage(k, &xs[k]).1;
            }
        }
    }
}

impl NmpcController {
    /// The reference over the horizon (module doc).
    pub(super) fn horizon_of(&self, r: &FlatReference) -> Horizon {
        let v = &self.model.vehicle;
        let d = &r.position.d;
        let h = self.s.period;
        let mut hz = Horizon {
            p: [Vector3::zeros(); MAX_HORIZON + 1],
            v: [Vector3::zeros(); MAX_HORIZON + 1],
            b3: [Vector3::z(); MAX_HORIZON + 1],
            n: [Vector3::y(); MAX_HORIZON + 1],
            omega: Vector3::zeros(),
            z_ref: Vector4::repeat(1.0),
        };
        let g = Vector3::new(0.0, 0.0, v.gravity);
        let mut thrust0 = v.mass * v.gravity;
        for k in 0..=self.s.horizon {
            let tau = k as f64 * h;
            // Σ d_j τ^j / j! and its derivatives.
            let taylor = |from: usize| {
                let mut acc = Vector3::zeros();
                let mut c = 1.0;
                for (j, dj) in d.iter().enumerate().skip(from) {
                    acc += dj * c;
                    c *= tau / (j + 1 - from) as f64;
                }
                acc
            };
            let (p, vel, a) = (taylor(0), taylor(1), taylor(2));
            let thrust_acc = a + g - v.drag_acceleration(self.drag, &p, &vel);
            let mut psi = 0.0;
            let mut c = 1.0;
            for (j, y) in r.yaw.iter().enumerate() {
                psi += y * c;
                c *= tau / (j + 1) as f64;
            }
            hz.p[k] = p;
            hz.v[k] = vel;
            let n = thrust_acc.norm();
            hz.b3[k] = if n > 1e-9 * v.gravity {
                thrust_acc / n
            } else {
                Vector3::z()
            };
            hz.n[k] = Vector3::new(-psi.sin(), psi.cos(), 0.0);
            if k == 0 {
                thrust0 = v.mass * n;
            }
        }
        hz.omega = attitude_feed_forward(r, v, Some(self.drag)).omega;
        let f = self.inv_allocation * Vector4::new(thrust0, 0.0, 0.0, 0.0) / self.share;
        hz.z_ref = f.map(|c| {
            c.clamp(
                self.s.limits.thrust_min_ratio,
                self.s.limits.thrust_max_ratio,
            )
        });
        hz
    }
}
