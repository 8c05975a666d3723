//! Errors for bad input. They name the source and the field so a user can find the problem.

/// Bad input data: a message or file whose contents cannot be used.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum InputError {
    /// A field has a value that cannot be used (for example `angle_increment = 0`).
    #[error("{source_name}: field `{field}`: {message}")]
    BadField {
        source_name: String,
        field: String,
        message: String,
    },
    /// Buffer sizes do not agree with the declared dimensions.
    #[error("{source_name}: field `{field}`: expected {expected} elements, found {found}")]
    SizeMismatch {
        source_name: String,
        field: String,
        expected: usize,
        found: usize,
    },
}

impl InputError {
    pub fn bad_field(
        source: impl Into<String>,
        field: impl Into<String>,
        message: impl Into<String>,
    ) -> Self {
        InputError::BadField {
            source_name: source.into(),
            field: field.into(),
            message: message.into(),
        }
    }
}
