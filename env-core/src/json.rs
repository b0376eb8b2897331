//! JSON input (configurations, reset options, policy configurations, saved
//! envs) parsed with the path of the offending field in every error, e.g.
//! `reward.w_cadence: invalid type: string "x", expected f64 at line 1
//! column 30`, where serde alone names only the line and column.

use serde::de::DeserializeOwned;

/// Parses `text`; an error message starts with the dotted path of the
/// field it is about (none for the top level).
pub(crate) fn from_str<T: DeserializeOwned>(text: &str) -> Result<T, String> {
    let mut de = serde_json::Deserializer::from_str(text);
    let value = serde_path_to_error::deserialize(&mut de).map_err(|e| message(&e))?;
    de.end().map_err(|e| e.to_string())?;
    Ok(value)
}

fn message(e: &serde_path_to_error::Error<serde_json::Error>) -> String {
    let path = e.path().to_string();
    if path.is_empty() || path == "." {
        e.inner().to_string()
    } else {
        format!("{path}: {}", e.inner())
    }
}

#[cfg(test)]
mod tests {
    use crate::env::{EnvConfig, ResetOptions};

    #[test]
    fn errors_name_the_field() {
        let err = EnvConfig::from_json(r#"{"reward": {"w_cadence": "x"}}"#)
            .unwrap_err()
            .to_string();
        assert!(err.contains("reward.w_cadence: invalid type: string"), "{err}");
        let err = ResetOptions::from_json(r#"{"wind": {"mean_mps": [1]}}"#)
            .unwrap_err()
            .to_string();
        assert!(err.contains("wind.mean_mps: invalid type"), "{err}");
        let err = EnvConfig::from_json(r#"{"lookahead_m": [1, "a"]}"#)
            .unwrap_err()
            .to_string();
        assert!(err.contains("lookahead_m[1]: invalid type"), "{err}");
        let err = EnvConfig::from_json(r#"{"nope": 1}"#).unwrap_err().to_string();
        assert!(err.contains("unknown field `nope`"), "{err}");
        let err = EnvConfig::from_json(r#"{} x"#).unwrap_err().to_string();
        assert!(err.contains("trailing characters"), "{err}");
    }
}
