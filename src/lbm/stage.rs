//! stub
use crate::artifacts::{StageOutcome, Store};
use crate::core::Result;
use std::path::Path;
pub struct LbmConfig;
pub fn load_config(_p: &Path) -> Result<LbmConfig> { todo!() }
pub fn run_stage(_c: &LbmConfig, _s: &Store, _f: bool) -> Result<StageOutcome> { todo!() }
