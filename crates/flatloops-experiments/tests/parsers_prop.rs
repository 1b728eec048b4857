//! Property tests of the parsers and of what they accept.
//!
//! * **Hostile input** (`*_never_panic`): every parser (scenario,
//!   comparison spec, sweep spec with its parameter check, results line,
//!   region-of-attraction spec) gets random bytes (400 cases per parser,
//!   2000 in all) and random
//!   mutations of every shipped file of its kind (deleted, repeated or
//!   replaced spans, and hostile tokens such as `1e308`, `nan`, `-1`, `[`
//!   put anywhere; 400 cases per parser, 2000 in all). None may panic;
//!   random bytes must be refused, and every refusal has a message. These
//!   are the functions the commands call before writing anything (the
//!   process-level exit status 2 and the empty output folder are tested in
//!   `crates/flatloops-cli/tests/robust.rs`).
//! * **Accepted ranges** (`*_fly_or_stop`): scenarios with every numeric
//!   field drawn within its accepted range (40 cases) and comparisons with
//!   random sensor noise and bias, wind, gusts, turbulence and plant
//!   changes within theirs (12 cases) fly to the end or stop with a
//!   diagnostic (time, reason, state), and no output they write holds a
//!   NaN or an infinity.

mod common;

use common::{parse, shipped, Kind, KINDS};
use flatloops_experiments::compare::{run_compare, CompareSpec};
use flatloops_experiments::output::{fly, summary_json, time_series_csv};
use flatloops_experiments::scenario::Scenario;
use proptest::prelude::*;

const TOKENS: [&str; 14] = [
    "1e308",
    "-1e308",
    "nan",
    "inf",
    "-1",
    "0",
    "\"x\"",
    "[",
    "]",
    "{",
    "=",
    "\n[zz]\n",
    "true",
    "18446744073709551616",
];

/// A mutation of one shipped file of `kind`.
fn mutate(kind: Kind) -> impl Strategy<Value = String> {
    let files = shipped(kind);
    (
        0..files.len(),
        prop::collection::vec(
            (
                0usize..4,
                any::<prop::sample::Index>(),
                0usize..40,
                0..TOKENS.len(),
            ),
            1..4,
        ),
    )
        .prop_map(move |(f, edits)| {
            let mut b = files[f].1.clone().into_bytes();
            for (op, at, len, tok) in edits {
                let i = at.index(b.len().max(1)).min(b.len());
                let j = (i + len).min(b.len());
                match op {
                    0 => {
                        b.drain(i..j);
                    }
                    1 => {
                        let span: Vec<u8> = b[i..j].to_vec();
                        b.splice(i..i, span);
                    }
                    2 => {
                        b.splice(i..j, TOKENS[tok].bytes());
                    }
                    _ => {
                        b.splice(i..i, TOKENS[tok].bytes());
                    }
                }
            }
            String::from_utf8_lossy(&b).into_owned()
        })
}

fn config(cases: u32) -> ProptestConfig {
    ProptestConfig {
        cases,
        failure_persistence: None,
        ..ProptestConfig::default()
    }
}

proptest! {
    #![proptest_config(config(400))]

    #[test]
    fn random_bytes_never_panic_and_are_refused(bytes in prop::collection::vec(any::<u8>(), 0..300)) {
        let text = String::from_utf8_lossy(&bytes);
        for kind in KINDS {
            match parse(kind, &text) {
                Ok(()) => prop_assert!(false, "{kind:?} accepted random bytes {text:?}"),
                Err(e) => prop_assert!(!e.trim().is_empty()),
            }
        }
    }
}

/// One property test per file kind: no mutation of a shipped file of that
/// kind panics, and every refusal has a message.
macro_rules! mutations_never_panic {
    ($($name:ident: $kind:expr;)*) => {
        proptest! {
            #![proptest_config(config(400))]
            $(
                #[test]
                fn $name(text in mutate($kind)) {
                    if let Err(e) = parse($kind, &text) {
                        prop_assert!(!e.trim().is_empty());
                    }
                }
            )*
        }
    };
}

mutations_never_panic! {
    mutated_scenarios_never_panic: Kind::Scenario;
    mutated_compare_specs_never_panic: Kind::Compare;
    mutated_sweep_specs_never_panic: Kind::Sweep;
    mutated_results_lines_never_panic: Kind::Results;
    mutated_tune_specs_never_panic: Kind::Tune;
    mutated_settings_files_never_panic: Kind::Settings;
    mutated_roa_specs_never_panic: Kind::Roa;
}

/// No NaN or infinity written as a number in `text` (JSON writes `null`).
fn assert_finite_text(what: &str, text: &str) -> Result<(), TestCaseError> {
    for bad in ["NaN", "nan", "inf"] {
        let found = text
            .split(|c: char| !(c.is_ascii_alphanumeric() || c == '-' || c == '.'))
            .any(|w| w.trim_start_matches('-') == bad);
        prop_assert!(!found, "{what} holds `{bad}`");
    }
    Ok(())
}

fn within(lo: f64, hi: f64) -> impl Strategy<Value = f64> {
    lo..=hi
}

proptest! {
    #![proptest_config(config(40))]

    #[test]
    fn scenarios_within_the_accepted_ranges_fly_or_stop(
        position in prop::array::uniform3(within(-1e3, 1e3)),
        attitude in prop::array::uniform3(within(-std::f64::consts::TAU, std::f64::consts::TAU)),
        velocity in prop::array::uniform3(within(-1e3, 1e3)),
        rates in prop::array::uniform3(within(-1e3, 1e3)),
        mismatch in prop::array::uniform3(within(-99.0, 1000.0)),
        gain in within(1e-3, 1e6),
        mass in within(1e-3, 900.0),
    ) {
        let text = format!(
            "name = \"p\"\n[vehicle]\npreset = \"paper\"\ndrag_model = \"velocity\"\nmass = {mass:e}\n\
             [trajectory]\nkind = \"hover\"\nposition = [0.0, 0.0, 1.0]\n\
             [initial_error]\nposition = {position:?}\nattitude = {attitude:?}\n\
             velocity = {velocity:?}\nrates = {rates:?}\n\
             [gains]\nk1 = [{gain:e}, 2.0, 2.0, 2.0, 2.0, 2.0]\nk2 = [2.0, 2.0, 2.0, 2.0, 2.0, {gain:e}]\n\
             [simulation]\nduration = 0.2\nstep = 0.001\ncontrol = \"held\"\ncontrol_rate = 1000.0\n\
             sample_interval = 0.01\n\
             [mismatch]\nmass = {:e}\nky = {:e}\nizz = {:e}\n",
            mismatch[0], mismatch[1], mismatch[2]
        );
        // Within range, the plant after the mismatch too (900 kg × 11).
        let sc = Scenario::from_toml(&text, "p.toml").map_err(|e| TestCaseError::fail(e.to_string()))?;
        let r = fly(&sc).map_err(|e| TestCaseError::fail(e.to_string()))?;
        if let Err(stop) = r.outcome.result() {
            let msg = stop.to_string();
            prop_assert!(msg.contains("t = ") && msg.contains("state"), "{msg}");
        }
        assert_finite_text("the time series", &time_series_csv(&r))?;
        assert_finite_text("the summary", &summary_json(&r))?;
    }
}

proptest! {
    #![proptest_config(config(12))]

    #[test]
    fn comparisons_within_the_accepted_ranges_fly_or_stop(
        bias in prop::array::uniform3(within(-1e3, 1e3)),
        noise in within(0.0, 1e3),
        wind in prop::array::uniform3(within(-100.0, 100.0)),
        gust in within(-100.0, 100.0),
        w20 in within(0.0, 100.0),
        mass in within(-50.0, 100.0),
        ky in within(-100.0, 500.0),
        feedback in prop::sample::select(vec!["true", "ekf", "hinf"]),
    ) {
        let text = format!(
            "vehicle = \"crazyflie\"\ndrag_model = \"velocity\"\ncontrollers = [\"flatness\", \"pid\"]\n\
             duration = 0.2\nfeedback = [\"{feedback}\"]\n\
             [sensors]\nposition_bias = {bias:?}\nattitude_noise = [{noise:e}, 0.0, 0.0]\n\
             [[flights]]\nname = \"hover\"\npath = {{ kind = \"hover\", position = [0.0, 0.0, 1.0] }}\n\
             [[disturbances]]\nname = \"d\"\nmass = {mass:e}\nky = {ky:e}\n\
             wind = {{ constant = {wind:?}, gusts = [{{ start = 0.05, duration = 0.1, amplitude = [{gust:e}, 0.0, 0.0] }}], \
             dryden = {{ altitude = 10.0, w20 = {w20:e}, airspeed = 3.0 }} }}\n"
        );
        let spec = CompareSpec::from_toml(&text, "c.toml").map_err(|e| TestCaseError::fail(e.to_string()))?;
        let rep = run_compare(&spec).map_err(|e| TestCaseError::fail(e.to_string()))?;
        for row in &rep.rows {
            if !(row.completed && row.finite) {
                let why = row.stop.clone().unwrap_or_default();
                prop_assert!(why.contains("t = ") && why.contains("state"), "{why:?}");
            }
        }
        assert_finite_text("compare.csv", &rep.csv())?;
        assert_finite_text("compare.md", &rep.markdown())?;
        let json = serde_json::to_string(&rep.rows).unwrap();
        assert_finite_text("the rows as JSON", &json)?;
    }
}
