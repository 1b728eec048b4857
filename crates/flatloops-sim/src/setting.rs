//! A setting out of range, as the sensor and wind settings report it.

/// A bad setting of one part of a scenario (`part` is `"sensor"` or
/// `"wind"`): the field, its value and what is allowed.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("{part} setting `{field}` = {value}: allowed {allowed}")]
pub struct SettingError {
    /// The part the setting belongs to.
    pub part: &'static str,
    /// Dotted name of the field within the part.
    pub field: String,
    /// The value given.
    pub value: String,
    /// The allowed range.
    pub allowed: &'static str,
}

impl SettingError {
    /// The error for `field` of `part` set to `value`.
    pub fn new(
        part: &'static str,
        field: impl Into<String>,
        value: impl ToString,
        allowed: &'static str,
    ) -> Self {
        Self {
            part,
            field: field.into(),
            value: value.to_string(),
            allowed,
        }
    }
}
