//! The embedded font, so text renders on a machine with no system fonts.
//!
//! The font is DejaVu Sans (Bitstream Vera licence, see
//! `assets/DejaVuSans-LICENSE.txt`), compiled into the library and
//! registered with plotters' `ab_glyph` text backend under the family name
//! `sans-serif`, which is the family every figure asks for. SVG files name
//! the same family, so a browser uses its own sans-serif face.

use std::sync::Once;

use plotters::style::FontStyle;

/// The bytes of DejaVu Sans, the face used for all text in PNG figures.
pub static DEJAVU_SANS: &[u8] = include_bytes!("../assets/DejaVuSans.ttf");

/// The family name figures use.
pub const FAMILY: &str = "sans-serif";

static REGISTER: Once = Once::new();

/// Registers the embedded font with plotters (once per process; cheap after
/// the first call). Every drawing function calls this first.
pub fn ensure_registered() {
    REGISTER.call_once(|| {
        for style in [FontStyle::Normal, FontStyle::Bold] {
            // The font is a fixed, valid file compiled into the crate: a
            // failure here is a build defect, caught by the tests.
            if plotters::style::register_font(FAMILY, style, DEJAVU_SANS).is_err() {
                panic!("embedded DejaVuSans.ttf is not a valid font");
            }
        }
    });
}
