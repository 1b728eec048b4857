//! The Lyapunov verdict rule of the output schema on a paper-form flight
//! whose error dynamics have a closed form.

use flatloops::control::PaperController;
use flatloops::quadrotor::State;
use flatloops_experiments::schema::verdict::{Lyapunov, VERDICT_WINDOW};
use flatloops_sim::bench::paper_setup;
use flatloops_sim::flight::Timing;
use flatloops_sim::simulate::ControlMode;
use nalgebra::Vector6;

/// K₁ = K₂ = 2·I and a position error δ in x alone: e₁(0) = δ, e₂(0) = K₁δ = 2δ,
/// so e₂ = 2δe^{−2t}, e₁ = δ(1 + 2t)e^{−2t} and the paper's
/// V/(V(0)e^{−4t}) = ((1 + 2t)² + 4)/5, which exceeds 1 from the first instant:
/// eq. (38) fails, while the certificate's bound holds.
#[test]
fn lyapunov_verdicts_match_the_closed_form() {
    let mut f = paper_setup().flight;
    f.initial_error = State::zeros();
    f.initial_error[0] = 0.1;
    f.controller =
        PaperController::new(f.plant, Vector6::repeat(2.0), Vector6::repeat(2.0)).unwrap();
    f.timing = Timing {
        steps: 10_000,
        step: 1e-3,
        control: ControlMode::Continuous,
        steps_per_update: 1,
        steps_per_sample: 10,
    };
    let mut lyap = Lyapunov::new(4.0, 2.0);
    let mut expected_max: f64 = 0.0;
    let mut v0 = None;
    let mut judged = true;
    let (_, outcome) = f.run(|s| {
        lyap.add(s);
        let v0 = *v0.get_or_insert(s.v_paper);
        if judged && s.v_paper < VERDICT_WINDOW * v0 {
            judged = false;
        }
        if judged {
            expected_max = expected_max.max(((1.0 + 2.0 * s.t).powi(2) + 4.0) / 5.0);
        }
    });
    assert!(outcome.is_completed());
    let r = lyap.report();
    assert!(!r.paper.derivative_held && !r.paper.bound_held);
    assert_eq!(r.paper.first_violation, Some(0.01));
    let rel = (r.paper.max_bound_ratio - expected_max).abs() / expected_max;
    assert!(
        rel < 1e-6,
        "max ratio {} vs closed form {}",
        r.paper.max_bound_ratio,
        expected_max
    );
    assert!(
        expected_max > 5.0,
        "the transient is long enough to show the cross term"
    );
    let cert =
        flatloops::lyapunov::Certificate::new(&Vector6::repeat(2.0), &Vector6::repeat(2.0), 0.5)
            .unwrap();
    assert!((cert.rate - 2.0).abs() < 1e-12);
    assert!(
        r.certificate.bound_held && r.certificate.derivative_held,
        "{:?}",
        r.certificate
    );
}
