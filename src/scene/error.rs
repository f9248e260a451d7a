//! Scene errors and warnings. Every problem names the file, the JSON pointer
//! of the offending object (as glTF-Validator does, e.g.
//! `/meshes/0/primitives/1/indices`) and what is wrong, so a user can find it
//! in a file they did not write.

use std::fmt;

/// A problem that stops the scene from loading (CLI exit code 3).
#[derive(Debug, thiserror::Error)]
pub enum SceneError {
    /// The file could not be read at all.
    #[error("{file}: cannot read: {source}")]
    Io {
        file: String,
        #[source]
        source: std::io::Error,
    },
    /// The content is invalid at `pointer`.
    #[error("{file}: {pointer}: {problem}")]
    Invalid { file: String, pointer: String, problem: String },
}

impl SceneError {
    pub fn invalid(file: impl Into<String>, pointer: impl Into<String>, problem: impl Into<String>) -> Self {
        SceneError::Invalid { file: file.into(), pointer: pointer.into(), problem: problem.into() }
    }

    /// The JSON pointer of the offending object, when there is one.
    pub fn pointer(&self) -> Option<&str> {
        match self {
            SceneError::Invalid { pointer, .. } => Some(pointer),
            SceneError::Io { .. } => None,
        }
    }
}

/// A problem that does not stop rendering (unknown extension, unused object,
/// a second UV set that is ignored...).
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct SceneWarning {
    pub pointer: String,
    pub message: String,
}

impl fmt::Display for SceneWarning {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}: {}", self.pointer, self.message)
    }
}
