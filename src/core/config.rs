//! Reading stage config files: JSON text -> `serde_json::Value`; each
//! stage then deserialises into its plain serde struct and validates.
use super::error::{CalibError, Result};
use serde_json::Value;
use std::path::Path;

/// Reads a JSON file; a missing or malformed file is bad input (exit 2).
pub fn read_json(path: &Path) -> Result<Value> {
    let text = std::fs::read_to_string(path).map_err(|e| CalibError::bad_file(path.display(), format!("cannot read: {e}")))?;
    serde_json::from_str(&text).map_err(|e| CalibError::bad_file(path.display(), format!("not valid JSON: {e}")))
}

#[cfg(test)]
mod tests {
    #[test]
    fn missing_and_malformed_files_are_bad_input() {
        let p = std::env::temp_dir().join(format!("calib-cfg-{}.json", std::process::id()));
        assert_eq!(super::read_json(&p).unwrap_err().exit_code(), 2);
        std::fs::write(&p, "{ nope").unwrap();
        let e = super::read_json(&p).unwrap_err();
        assert_eq!(e.exit_code(), 2);
        assert!(e.to_string().contains("not valid JSON"));
        std::fs::write(&p, r#"{"a": 1}"#).unwrap();
        assert_eq!(super::read_json(&p).unwrap()["a"], 1);
        let _ = std::fs::remove_file(&p);
    }
}
