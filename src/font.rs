//! The font plots and labels are drawn with. The binary carries its own (DejaVu Sans, licence in
//! `assets/`): servers often have no font configuration at all.

use std::sync::Once;

use plotters::style::FontStyle;

/// Register the font as plotters' "sans-serif" (once per process).
pub fn register() {
    static ONCE: Once = Once::new();
    ONCE.call_once(|| {
        plotters::style::register_font(
            "sans-serif",
            FontStyle::Normal,
            include_bytes!("../assets/DejaVuSans.ttf"),
        )
        .unwrap_or_else(|_| panic!("the embedded font is a valid TrueType file"));
    });
}
