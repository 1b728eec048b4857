//! Column names of a flight's time series and of the comparison table.
//!
//! A time series has one row per sample. Paper-form flights write every
//! column below; four-input flights write `t`, the state, the reference and
//! the inputs `u1..u4` = (U1, τx, τy, τz), without virtual setpoints or V.

/// Time \[s\].
pub const TIME: &str = "t";
/// The state x1…x12 in the paper's order.
pub const STATE: [&str; 12] = [
    "x1", "x2", "x3", "x4", "x5", "x6", "x7", "x8", "x9", "x10", "x11", "x12",
];
/// The reference of x1…x12.
pub const REFERENCE: [&str; 12] = [
    "x1_ref", "x2_ref", "x3_ref", "x4_ref", "x5_ref", "x6_ref", "x7_ref", "x8_ref", "x9_ref",
    "x10_ref", "x11_ref", "x12_ref",
];
/// The virtual setpoints x*₇…x*₁₂ of the outer loop.
pub const VIRTUAL: [&str; 6] = [
    "x7_virt", "x8_virt", "x9_virt", "x10_virt", "x11_virt", "x12_virt",
];
/// The inputs u1…uK (K ≤ 12), consecutive from `u1`.
pub const INPUT: [&str; 12] = [
    "u1", "u2", "u3", "u4", "u5", "u6", "u7", "u8", "u9", "u10", "u11", "u12",
];

/// The columns of one Lyapunov function: V, V̇ and its bound V(0)·e^{−rate·t}.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct LyapunovColumns {
    /// V.
    pub value: &'static str,
    /// V̇ along the motion.
    pub rate: &'static str,
    /// The exponential bound.
    pub bound: &'static str,
    /// A label for humans.
    pub label: &'static str,
}

/// The paper's V = ½(|e₁|² + |e₂|²).
pub const V_PAPER: LyapunovColumns = LyapunovColumns {
    value: "v_paper",
    rate: "v_paper_dot",
    bound: "v_paper_bound",
    label: "paper's V (eq. 32)",
};
/// The weighted certificate V_c.
pub const V_CERT: LyapunovColumns = LyapunovColumns {
    value: "v_cert",
    rate: "v_cert_dot",
    bound: "v_cert_bound",
    label: "certificate V_c",
};

/// The header of a time series with `inputs` input columns, and with the
/// virtual setpoints and the Lyapunov columns when `paper_form`.
pub fn time_series_header(inputs: usize, paper_form: bool) -> String {
    header(STATE.len(), inputs, paper_form)
}

/// The header of a chain flight's time series (the flexible-joint arm):
/// `t`, `states` state columns, their setpoints and `inputs` inputs.
pub fn chain_series_header(states: usize, inputs: usize) -> String {
    header(states, inputs, false)
}

fn header(states: usize, inputs: usize, paper_form: bool) -> String {
    let states = states.min(STATE.len());
    let mut cols: Vec<&str> = vec![TIME];
    cols.extend(&STATE[..states]);
    cols.extend(&REFERENCE[..states]);
    if paper_form {
        cols.extend(VIRTUAL);
    }
    cols.extend(&INPUT[..inputs.min(INPUT.len())]);
    if paper_form {
        for l in [V_PAPER, V_CERT] {
            cols.extend([l.value, l.rate, l.bound]);
        }
    }
    cols.join(",")
}

/// Comparison table: the flight's name.
pub const FLIGHT: &str = "flight";
/// Comparison table: the disturbance's name.
pub const DISTURBANCE: &str = "disturbance";
/// Comparison table: the controller's name.
pub const CONTROLLER: &str = "controller";
/// Comparison table: what the controller saw.
pub const FEEDBACK: &str = "feedback";
/// Comparison table: the run's seed.
pub const SEED: &str = "seed";
/// Comparison table and sweeps: columns that label a row rather than
/// measure it.
pub const LABELS: [&str; 7] = [
    FLIGHT,
    DISTURBANCE,
    CONTROLLER,
    FEEDBACK,
    SEED,
    "run",
    "index",
];

/// The region-of-attraction table (`roa.csv`), in order: one row per
/// controller, kind of error (`axis`) and size of the error (`size`, in
/// `unit`), with the flights flown, those that converged and their
/// `fraction`.
pub const ROA: [&str; 7] = [
    CONTROLLER,
    "axis",
    "size",
    "unit",
    "flights",
    "converged",
    "fraction",
];

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn header_of_the_paper_form_is_the_documented_one() {
        let h = time_series_header(6, true);
        assert!(h.starts_with("t,x1,x2,"));
        assert!(h.contains(",x12,x1_ref,"));
        assert!(h.contains(",x12_ref,x7_virt,"));
        assert!(h.ends_with(",u6,v_paper,v_paper_dot,v_paper_bound,v_cert,v_cert_dot,v_cert_bound"));
        assert_eq!(h.split(',').count(), 1 + 12 + 12 + 6 + 6 + 6);
        let h4 = time_series_header(4, false);
        assert!(h4.ends_with(",x12_ref,u1,u2,u3,u4"));
        let arm = chain_series_header(8, 2);
        assert_eq!(
            arm,
            "t,x1,x2,x3,x4,x5,x6,x7,x8,x1_ref,x2_ref,x3_ref,x4_ref,x5_ref,x6_ref,x7_ref,x8_ref,u1,u2"
        );
    }
}
