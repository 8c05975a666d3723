//! Errors for bad evaluation input. They name the file, line and field so a user can fix the data.

use std::path::PathBuf;

/// Why an evaluation input could not be used.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum EvalError {
    /// A value passed to the online API cannot be scored (for example a NaN position).
    #[error("{what}: {message}")]
    BadInput { what: String, message: String },
    /// The same id appears twice in one frame; CLEAR-MOT needs one entry per object per frame.
    #[error("frame {frame}: {side} id {id} appears more than once")]
    DuplicateId {
        frame: i64,
        side: &'static str,
        id: u64,
    },
    /// Frames must be given in increasing order (the events depend on the previous frame).
    #[error("frame {frame} is not after the previous frame {previous}")]
    FrameOrder { frame: i64, previous: i64 },
    /// A row of an input file cannot be parsed.
    #[error("{}:{line}: {message}", path.display())]
    Parse {
        path: PathBuf,
        line: usize,
        message: String,
    },
    /// An input file cannot be read.
    #[error("{}: {message}", path.display())]
    Io { path: PathBuf, message: String },
    /// A configuration value is out of range.
    #[error("config field `{field}`: {message}")]
    Config {
        field: &'static str,
        message: String,
    },
}

impl EvalError {
    pub(crate) fn bad(what: impl Into<String>, message: impl Into<String>) -> Self {
        EvalError::BadInput {
            what: what.into(),
            message: message.into(),
        }
    }
}
