//! `lmpgran sweep collect DIR`: the cells' results beside Table A.3.

use std::path::Path;

pub fn collect(dir: &Path) -> Result<(), String> {
    Err(format!("sweep collect {}: not built yet", dir.display()))
}
