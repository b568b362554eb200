//! The TrueType font of figure text. No font is shipped: one is read from
//! the system at first use ($LMPGRAN_FONT, else where the common
//! distributions install DejaVu Sans or Liberation Sans).

use plotters::style::FontStyle;
use std::path::{Path, PathBuf};
use std::sync::OnceLock;

/// The family name figure text is drawn in.
pub(crate) const FAMILY: &str = "sans-serif";

/// Where a sans-serif TrueType font is found on common systems.
pub(crate) const SYSTEM_FONTS: &[&str] = &[
    "/usr/share/fonts/truetype/dejavu/DejaVuSans.ttf", // Debian, Ubuntu (fonts-dejavu-core)
    "/usr/share/fonts/TTF/DejaVuSans.ttf",             // Arch
    "/usr/share/fonts/dejavu-sans-fonts/DejaVuSans.ttf", // Fedora
    "/usr/share/fonts/dejavu/DejaVuSans.ttf",
    "/usr/share/fonts/truetype/liberation/LiberationSans-Regular.ttf",
    "/usr/share/fonts/liberation-sans/LiberationSans-Regular.ttf",
    "/System/Library/Fonts/Supplemental/Arial.ttf", // macOS
    "C:\\Windows\\Fonts\\arial.ttf",
];

/// Registers the font once per process; every figure calls this first.
pub(crate) fn ensure() -> Result<(), String> {
    static LOADED: OnceLock<Result<(), String>> = OnceLock::new();
    LOADED
        .get_or_init(|| {
            let explicit = std::env::var_os("LMPGRAN_FONT").map(PathBuf::from);
            let (path, bytes) = find(explicit.as_deref(), SYSTEM_FONTS)?;
            // plotters keeps fonts for the life of the process.
            let bytes: &'static [u8] = Box::leak(bytes.into_boxed_slice());
            plotters::style::register_font(FAMILY, FontStyle::Normal, bytes).map_err(|_| {
                format!(
                    "{} is not a TrueType font usable for figure text",
                    path.display()
                )
            })
        })
        .clone()
}

/// The font file: `explicit` if given (it must be readable), else the first
/// readable of `candidates`.
pub(crate) fn find(
    explicit: Option<&Path>,
    candidates: &[&str],
) -> Result<(PathBuf, Vec<u8>), String> {
    if let Some(p) = explicit {
        return std::fs::read(p)
            .map(|b| (p.to_path_buf(), b))
            .map_err(|e| format!("LMPGRAN_FONT={}: cannot read it: {e}", p.display()));
    }
    for c in candidates {
        if let Ok(b) = std::fs::read(c) {
            return Ok((PathBuf::from(c), b));
        }
    }
    Err(format!(
        "no TrueType font for figure text (looked for {}): install one \
         (Debian: apt-get install fonts-dejavu-core) or set LMPGRAN_FONT to a .ttf file",
        candidates.join(", ")
    ))
}
