//! Input errors: each names the file, the key and the reason, and maps to exit code 2.

use std::path::{Path, PathBuf};

/// Bad user input (scenario, envelope, trace or command-line value).
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("{}: {key}: {reason}", .file.display())]
pub struct InputError {
    pub file: PathBuf,
    pub key: String,
    pub reason: String,
}

impl InputError {
    /// An error about `key` in `file`.
    pub fn new(file: &Path, key: impl Into<String>, reason: impl Into<String>) -> Self {
        Self {
            file: file.to_path_buf(),
            key: key.into(),
            reason: reason.into(),
        }
    }

    /// A TOML parse or shape error, located at its table and line.
    pub fn from_toml(file: &Path, text: &str, err: &toml::de::Error) -> Self {
        let (key, line) = match err.span() {
            Some(span) => {
                let start = span.start.min(text.len());
                let line = text[..start].matches('\n').count() + 1;
                let line_end = text[start..].find('\n').map_or(text.len(), |i| start + i);
                let table = text[..line_end]
                    .lines()
                    .rev()
                    .map(|l| l.split('#').next().unwrap_or("").trim())
                    .find(|l| l.starts_with('['))
                    .unwrap_or("(top level)")
                    .to_string();
                (table, format!("line {line}: "))
            }
            None => ("(document)".to_string(), String::new()),
        };
        Self::new(file, key, format!("{line}{}", err.message().trim()))
    }
}
