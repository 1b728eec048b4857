//! The NMPC's prediction model: the nominal rigid body driven by four rotor
//! thrusts, one RK4 step with the thrusts held, and the exact adjoint
//! (vector–Jacobian product) of that step.
//!
//! State `x = [p (0..3), v (3..6), q = (w, x, y, z) (6..10), ω (10..13)]`,
//! the truth plant's layout without the rotor states; input `f` = rotor
//! thrusts \[N\], wrench `[U1, τ] = B f` (the airframe's allocation):
//!
//! ```text
//! ṗ = v
//! v̇ = (U1/m) b₃(q) − g e₃ + A(p, v)/m,      b₃(q) = h(q)/|q|²
//! q̇ = ½ q ⊗ (0, ω) = ½ Ξ(q) ω = ½ Ω(ω) q
//! ω̇ = J⁻¹(τ − ω × Jω)
//! ```
//!
//! with `h(q) = [2(xz + wy), 2(yz − wx), w² − x² − y² + z²]`, so b₃ is the
//! body z axis of the normalised quaternion, as in the truth plant. A step
//! is classical RK4 followed by the renormalisation `q ← q/|q|`.
//!
//! ## Adjoint
//!
//! For a co-state `a = (a_p, a_v, a_q, a_ω)` of ẋ, with `c = −K/m` on the
//! drag's source, `b = J⁻¹a_ω`:
//!
//! ```text
//! ∂/∂p: c∘a_v (drag on position)        ∂/∂v: a_p + c∘a_v (drag on velocity)
//! ∂/∂q: (U1/m)[(∂h/∂q)ᵀa_v/|q|² − 2q (h·a_v)/|q|⁴] + ½ Ω(ω)ᵀ a_q
//! ∂/∂ω: ½ Ξ(q)ᵀ a_q + J(ω × b) − (Jω) × b
//! ∂/∂f: Bᵀ [b₃·a_v/m, b]
//! ```
//!
//! (the ω term from `∂(ω × Jω)/∂ω = [ω]×J − [Jω]×`). Through RK4 the stages
//! are reversed in turn, and through the renormalisation
//! `a ← (a − q̂(q̂·a))/|q|`. The tests check both against central
//! differences.

use crate::params::{DragModel, Vehicle};
use nalgebra::{Matrix4, SVector, Vector3, Vector4};

/// The predicted state (layout in the module doc).
pub type State = SVector<f64, 13>;

/// The nominal rigid body with its rotor allocation.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RigidBody {
    /// Mass, gravity, drag, inertia.
    pub vehicle: Vehicle,
    /// The drag model of the prediction.
    pub drag: DragModel,
    /// `[U1, τx, τy, τz]ᵀ = B f`.
    pub allocation: Matrix4<f64>,
}

/// `h(q)` of the module doc and `|q|²`.
#[inline]
fn h_of(q: &Vector4<f64>) -> (Vector3<f64>, f64) {
    let (w, x, y, z) = (q[0], q[1], q[2], q[3]);
    (
        Vector3::new(
            2.0 * (x * z + w * y),
            2.0 * (y * z - w * x),
            w * w - x * x - y * y + z * z,
        ),
        q.norm_squared(),
    )
}

/// `½ q ⊗ (0, ω)`.
#[inline]
fn q_rate(q: &Vector4<f64>, om: &Vector3<f64>) -> Vector4<f64> {
    let (w, x, y, z) = (q[0], q[1], q[2], q[3]);
    let (a, b, c) = (om[0], om[1], om[2]);
    Vector4::new(
        -x * a - y * b - z * c,
        w * a + y * c - z * b,
        w * b + z * a - x * c,
        w * c + x * b - y * a,
    ) * 0.5
}

/// `(∂b₃/∂q)ᵀ a` for `b₃(q) = h(q)/|q|²`.
#[inline]
pub fn b3_adjoint(q: &Vector4<f64>, a: &Vector3<f64>) -> Vector4<f64> {
    let (hq, n2) = h_of(q);
    let (w, x, y, z) = (q[0], q[1], q[2], q[3]);
    // (∂h/∂q)ᵀ a, rows of ∂h/∂q over (w, x, y, z).
    let dh_t_a = Vector4::new(
        2.0 * y * a[0] - 2.0 * x * a[1] + 2.0 * w * a[2],
        2.0 * z * a[0] - 2.0 * w * a[1] - 2.0 * x * a[2],
        2.0 * w * a[0] + 2.0 * z * a[1] - 2.0 * y * a[2],
        2.0 * x * a[0] + 2.0 * y * a[1] + 2.0 * z * a[2],
    );
    dh_t_a / n2 - q * (2.0 * hq.dot(a) / (n2 * n2))
}

/// `(∂b₁/∂q)ᵀ a` for `b₁(q) = k(q)/|q|²`,
/// `k = [w² + x² − y² − z², 2(xy + wz), 2(xz − wy)]`.
#[inline]
pub fn b1_adjoint(q: &Vector4<f64>, a: &Vector3<f64>) -> Vector4<f64> {
    let (w, x, y, z) = (q[0], q[1], q[2], q[3]);
    let n2 = q.norm_squared();
    let k = Vector3::new(
        w * w + x * x - y * y - z * z,
        2.0 * (x * y + w * z),
        2.0 * (x * z - w * y),
    );
    let dk_t_a = Vector4::new(
        2.0 * w * a[0] + 2.0 * z * a[1] - 2.0 * y * a[2],
        2.0 * x * a[0] + 2.0 * y * a[1] + 2.0 * z * a[2],
        -2.0 * y * a[0] + 2.0 * x * a[1] - 2.0 * w * a[2],
        -2.0 * z * a[0] + 2.0 * w * a[1] + 2.0 * x * a[2],
    );
    dk_t_a / n2 - q * (2.0 * k.dot(a) / (n2 * n2))
}

impl RigidBody {
    /// The body's z axis `b₃(q)` of a (not necessarily unit) quaternion.
    #[inline]
    pub fn b3(q: &Vector4<f64>) -> Vector3<f64> {
        let (h, n2) = h_of(q);
        h / n2
    }

    /// The body's x axis `b₁(q)` of a (not necessarily unit) quaternion.
    #[inline]
    pub fn b1(q: &Vector4<f64>) -> Vector3<f64> {
        let (w, x, y, z) = (q[0], q[1], q[2], q[3]);
        Vector3::new(
            w * w + x * x - y * y - z * z,
            2.0 * (x * y + w * z),
            2.0 * (x * z - w * y),
        ) / q.norm_squared()
    }

    /// The wrench `B f`.
    #[inline]
    pub fn wrench(&self, f: &Vector4<f64>) -> Vector4<f64> {
        self.allocation * f
    }

    /// `ẋ` under the wrench `w = [U1, τ]`.
    #[inline]
    pub fn derivative(&self, x: &State, w: &Vector4<f64>) -> State {
        let v = &self.vehicle;
        let p = x.fixed_rows::<3>(0).into_owned();
        let vel = x.fixed_rows::<3>(3).into_owned();
        let q = x.fixed_rows::<4>(6).into_owned();
        let om = x.fixed_rows::<3>(10).into_owned();
        let acc = Self::b3(&q) * (w[0] / v.mass) - Vector3::new(0.0, 0.0, v.gravity)
            + v.drag_acceleration(self.drag, &p, &vel);
        let j = Vector3::from(v.inertia());
        let tau = Vector3::new(w[1], w[2], w[3]);
        let om_dot = (tau - om.cross(&j.component_mul(&om))).component_div(&j);
        let mut d = State::zeros();
        d.fixed_rows_mut::<3>(0).copy_from(&vel);
        d.fixed_rows_mut::<3>(3).copy_from(&acc);
        d.fixed_rows_mut::<4>(6).copy_from(&q_rate(&q, &om));
        d.fixed_rows_mut::<3>(10).copy_from(&om_dot);
        d
    }

    /// The adjoint of [`derivative`](Self::derivative): for the co-state
    /// `a` of ẋ, `(aᵀ∂ẋ/∂x, aᵀ∂ẋ/∂w)`.
    #[inline]
    pub fn derivative_adjoint(
        &self,
        x: &State,
        w: &Vector4<f64>,
        a: &State,
    ) -> (State, Vector4<f64>) {
        let v = &self.vehicle;
        let q = x.fixed_rows::<4>(6).into_owned();
        let om = x.fixed_rows::<3>(10).into_owned();
        let a_p = a.fixed_rows::<3>(0).into_owned();
        let a_v = a.fixed_rows::<3>(3).into_owned();
        let a_q = a.fixed_rows::<4>(6).into_owned();
        let a_w = a.fixed_rows::<3>(10).into_owned();
        let c = Vector3::from(v.drag()) / (-v.mass);
        let j = Vector3::from(v.inertia());
        let mut g = State::zeros();

        // p and v.
        let cav = c.component_mul(&a_v);
        match self.drag {
            DragModel::Position => {
                g.fixed_rows_mut::<3>(0).copy_from(&cav);
                g.fixed_rows_mut::<3>(3).copy_from(&a_p);
            }
            DragModel::Velocity => g.fixed_rows_mut::<3>(3).copy_from(&(a_p + cav)),
        }

        // q: thrust direction and quaternion kinematics.
        let (hq, n2) = h_of(&q);
        let (qw, qx, qy, qz) = (q[0], q[1], q[2], q[3]);
        let g_b3 = b3_adjoint(&q, &a_v) * (w[0] / v.mass);
        // ½ Ω(ω)ᵀ a_q.
        let (oa, ob, oc) = (om[0], om[1], om[2]);
        let omega_t = Vector4::new(
            oa * a_q[1] + ob * a_q[2] + oc * a_q[3],
            -oa * a_q[0] - oc * a_q[2] + ob * a_q[3],
            -ob * a_q[0] + oc * a_q[1] - oa * a_q[3],
            -oc * a_q[0] - ob * a_q[1] + oa * a_q[2],
        ) * 0.5;
        g.fixed_rows_mut::<4>(6).copy_from(&(g_b3 + omega_t));

        // ω: ½ Ξ(q)ᵀ a_q + J(ω × b) − (Jω) × b.
        let xi_t = Vector3::new(
            -qx * a_q[0] + qw * a_q[1] + qz * a_q[2] - qy * a_q[3],
            -qy * a_q[0] - qz * a_q[1] + qw * a_q[2] + qx * a_q[3],
            -qz * a_q[0] + qy * a_q[1] - qx * a_q[2] + qw * a_q[3],
        ) * 0.5;
        let b = a_w.component_div(&j);
        let jw = j.component_mul(&om);
        let g_om = xi_t + j.component_mul(&om.cross(&b)) - jw.cross(&b);
        g.fixed_rows_mut::<3>(10).copy_from(&g_om);

        // The wrench.
        let gw = Vector4::new(hq.dot(&a_v) / n2 / v.mass, b[0], b[1], b[2]);
        (g, gw)
    }

    /// One RK4 step of size `h` with the rotor thrusts `f` held, then the
    /// quaternion renormalised.
    #[inline]
    pub fn step(&self, x: &State, f: &Vector4<f64>, h: f64) -> State {
        self.step_stages(x, f, h).0
    }

    /// The step, with the stage states `x, x + h/2 k₁, x + h/2 k₂, x + h k₃`
    /// and the unnormalised result, for the adjoint.
    #[inline]
    fn step_stages(&self, x: &State, f: &Vector4<f64>, h: f64) -> (State, [State; 4], State) {
        let w = self.wrench(f);
        let k1 = self.derivative(x, &w);
        let x2 = x + k1 * (0.5 * h);
        let k2 = self.derivative(&x2, &w);
        let x3 = x + k2 * (0.5 * h);
        let k3 = self.derivative(&x3, &w);
        let x4 = x + k3 * h;
        let k4 = self.derivative(&x4, &w);
        let raw = x + (k1 + (k2 + k3) * 2.0 + k4) * (h / 6.0);
        let mut out = raw;
        let n = raw.fixed_rows::<4>(6).norm();
        for i in 6..10 {
            out[i] /= n;
        }
        (out, [*x, x2, x3, x4], raw)
    }

    /// The adjoint of [`step`](Self::step): for the co-state `lambda` of the
    /// step's result, `(λᵀ∂x⁺/∂x, λᵀ∂x⁺/∂f)`.
    pub fn step_adjoint(
        &self,
        x: &State,
        f: &Vector4<f64>,
        h: f64,
        lambda: &State,
    ) -> (State, Vector4<f64>) {
        let w = self.wrench(f);
        let (_, xs, raw) = self.step_stages(x, f, h);
        // Through the renormalisation.
        let mut l = *lambda;
        let q = raw.fixed_rows::<4>(6).into_owned();
        let n = q.norm();
        let qh = q / n;
        let lq = lambda.fixed_rows::<4>(6).into_owned();
        let lq = (lq - qh * qh.dot(&lq)) / n;
        l.fixed_rows_mut::<4>(6).copy_from(&lq);
        // Through RK4: raw = x + h/6 (k1 + 2k2 + 2k3 + k4).
        let mut gx = l;
        let mut gw = Vector4::zeros();
        let mut ak = [l * (h / 6.0), l * (h / 3.0), l * (h / 3.0), l * (h / 6.0)];
        // k4 = F(x + h k3), k3 = F(x + h/2 k2), k2 = F(x + h/2 k1), k1 = F(x).
        let scale = [0.0, 0.5 * h, 0.5 * h, h];
        for s in (0..4).rev() {
            let (g, gws) = self.derivative_adjoint(&xs[s], &w, &ak[s]);
            gx += g;
            gw += gws;
            if s > 0 {
                ak[s - 1] += g * scale[s];
            }
        }
        (gx, self.allocation.transpose() * gw)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::quadrotor::mixer::Airframe;
    use nalgebra::UnitQuaternion;

    fn body(drag: DragModel) -> RigidBody {
        let mut vehicle = Vehicle::crazyflie();
        vehicle.ixx *= 0.8;
        vehicle.izz *= 1.3;
        vehicle.kx = 0.02;
        RigidBody {
            vehicle,
            drag,
            allocation: *Airframe::crazyflie().mixer().allocation(),
        }
    }

    fn state() -> State {
        let mut x = State::from_fn(|i, _| 0.3 * ((i as f64) * 1.3 + 0.2).sin());
        x[6] += 1.0;
        let n = x.fixed_rows::<4>(6).norm();
        for i in 6..10 {
            x[i] /= n * 1.05; // not unit: the stages are not either
        }
        x
    }

    /// Checks `grad` against central differences of `f` at `x` with step
    /// `e`, entry by entry, to `tol·(1 + |difference|)`.
    fn check_gradient<const D: usize>(
        what: &str,
        x: &SVector<f64, D>,
        grad: &SVector<f64, D>,
        e: f64,
        tol: f64,
        f: impl Fn(&SVector<f64, D>) -> f64,
    ) {
        for i in 0..D {
            let (mut xp, mut xm) = (*x, *x);
            xp[i] += e;
            xm[i] -= e;
            let fd = (f(&xp) - f(&xm)) / (2.0 * e);
            assert!(
                (fd - grad[i]).abs() < tol * (1.0 + fd.abs()),
                "{what}[{i}]: {fd} {}",
                grad[i]
            );
        }
    }

    #[test]
    fn derivative_adjoint_matches_central_differences() {
        for drag in [DragModel::Position, DragModel::Velocity] {
            let m = body(drag);
            let x = state();
            let w = Vector4::new(0.3, 1e-4, -2e-4, 5e-5);
            let a = State::from_fn(|i, _| ((i as f64) * 0.7 - 1.1).cos());
            let (gx, gw) = m.derivative_adjoint(&x, &w, &a);
            check_gradient("x", &x, &gx, 1e-6, 1e-6, |x| m.derivative(x, &w).dot(&a));
            check_gradient("w", &w, &gw, 1e-7, 1e-5, |w| m.derivative(&x, w).dot(&a));
        }
    }

    #[test]
    fn axis_adjoints_match_central_differences() {
        let q = state().fixed_rows::<4>(6).into_owned();
        let a = Vector3::new(0.3, -1.2, 0.7);
        let (g3, g1) = (b3_adjoint(&q, &a), b1_adjoint(&q, &a));
        for i in 0..4 {
            let e = 1e-6;
            let mut qp = q;
            let mut qm = q;
            qp[i] += e;
            qm[i] -= e;
            let fd3 = (RigidBody::b3(&qp) - RigidBody::b3(&qm)).dot(&a) / (2.0 * e);
            let fd1 = (RigidBody::b1(&qp) - RigidBody::b1(&qm)).dot(&a) / (2.0 * e);
            assert!((fd3 - g3[i]).abs() < 1e-8, "b3, q[{i}]: {fd3} {}", g3[i]);
            assert!((fd1 - g1[i]).abs() < 1e-8, "b1, q[{i}]: {fd1} {}", g1[i]);
        }
        // For a unit quaternion they are the rotation's axes.
        let u = UnitQuaternion::from_euler_angles(0.3, -0.2, 1.1);
        let qu = Vector4::new(u.w, u.i, u.j, u.k);
        let r = u.to_rotation_matrix();
        assert!((RigidBody::b3(&qu) - r.matrix().column(2)).norm() < 1e-15);
        assert!((RigidBody::b1(&qu) - r.matrix().column(0)).norm() < 1e-15);
    }

    #[test]
    fn step_adjoint_matches_central_differences() {
        for drag in [DragModel::Position, DragModel::Velocity] {
            let m = body(drag);
            let x = state();
            let f = Vector4::new(0.07, 0.065, 0.06, 0.071);
            let h = 0.02;
            let l = State::from_fn(|i, _| ((i as f64) * 0.9 + 0.4).sin());
            let (gx, gf) = m.step_adjoint(&x, &f, h, &l);
            check_gradient("x", &x, &gx, 1e-6, 1e-6, |x| m.step(x, &f, h).dot(&l));
            check_gradient("f", &f, &gf, 1e-7, 1e-5, |f| m.step(&x, f, h).dot(&l));
        }
    }
}
