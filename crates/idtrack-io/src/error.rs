//! Errors of this crate. Every error names the file; decoding errors also name the topic, the
//! message index on that topic and the field, so a user can find the bad record.

use std::path::{Path, PathBuf};

/// A field could not be decoded from a serialised message (ROS1 or CDR).
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("field `{field}`: {message}")]
pub struct DecodeError {
    /// Dotted field path, e.g. `header.frame_id` or `ranges`.
    pub field: String,
    pub message: String,
}

impl DecodeError {
    pub fn new(field: impl Into<String>, message: impl Into<String>) -> Self {
        DecodeError {
            field: field.into(),
            message: message.into(),
        }
    }
}

/// Errors reading or writing bags and recordings.
#[derive(Debug, thiserror::Error)]
pub enum IoError {
    /// The operating system refused (missing file, permissions, disk full).
    // The cause is part of the message, not a `source` too: printed as a chain it would show
    // twice ("No such file or directory (os error 2): No such file or directory (os error 2)").
    #[error("{}: {error}", path.display())]
    Os {
        path: PathBuf,
        error: std::io::Error,
    },
    /// The container (bag or MCAP) is corrupt, truncated or of an unsupported kind.
    #[error("{}: {message}", path.display())]
    Container { path: PathBuf, message: String },
    /// The requested topic is not in the file.
    #[error("{}: no topic `{topic}` (topics: {available})", path.display())]
    NoSuchTopic {
        path: PathBuf,
        topic: String,
        available: String,
    },
    /// The topic exists but carries another message type than the reader expects.
    #[error("{}: topic `{topic}` has type `{found}`, expected `{expected}`", path.display())]
    WrongType {
        path: PathBuf,
        topic: String,
        found: String,
        expected: String,
    },
    /// One message could not be decoded.
    #[error("{}: topic `{topic}`: message {index}: {error}", path.display())]
    Decode {
        path: PathBuf,
        topic: String,
        /// 0-based index of the message on its topic, in file order.
        index: u64,
        error: DecodeError,
    },
    /// A reader got another number of messages than the file's index lists (chunks that
    /// decompress to less than they should): the data read is incomplete.
    #[error("{}: topic `{topic}`: the index lists {indexed} messages but {read} were read (a corrupt chunk lost messages)", path.display())]
    CountMismatch {
        path: PathBuf,
        topic: String,
        indexed: u64,
        read: u64,
    },
    /// A message given to [`crate::RunWriter`] cannot be recorded losslessly.
    #[error("{}: cannot record {what} at stamp {stamp_ns} ns: {message}", path.display())]
    Unrecordable {
        path: PathBuf,
        what: &'static str,
        stamp_ns: i64,
        message: String,
    },
}

impl IoError {
    pub(crate) fn os(path: &Path, source: std::io::Error) -> Self {
        IoError::Os {
            path: path.to_path_buf(),
            error: source,
        }
    }
    pub(crate) fn container(path: &Path, message: impl Into<String>) -> Self {
        IoError::Container {
            path: path.to_path_buf(),
            message: message.into(),
        }
    }
    pub(crate) fn decode(path: &Path, topic: &str, index: u64, source: DecodeError) -> Self {
        IoError::Decode {
            path: path.to_path_buf(),
            topic: topic.to_string(),
            index,
            error: source,
        }
    }
}
