//! Stage sweep (filled below).
use crate::artifacts::{StageOutcome, Store};
use crate::core::{CalibError, Result};
use std::path::Path;

#[derive(Debug, Clone)]
pub struct DpmConfig;

pub fn load_config(_path: &Path) -> Result<DpmConfig> {
    Err(CalibError::Other("not yet".into()))
}

pub fn run_stage(_cfg: &DpmConfig, _store: &Store, _force: bool) -> Result<StageOutcome> {
    Err(CalibError::Other("not yet".into()))
}
