//! Why a robot description could not be read or imported: a URDF, an MJCF
//! (and the files it includes) or an SRDF. One error for the three formats,
//! every refusal at its file and line; each format names it after itself
//! ([`UrdfError`](super::UrdfError), [`MjcfError`](super::mjcf::MjcfError),
//! [`SrdfError`](super::srdf::SrdfError)).

use thiserror::Error;

/// A robot description that could not be read or imported.
#[derive(Debug, Error)]
pub enum DescriptionError {
    /// The file could not be read.
    #[error("{file}: cannot read: {source}")]
    Io {
        /// The file, as named.
        file: String,
        /// Why it could not be read.
        source: std::io::Error,
    },
    /// The description is at fault: the message names the element (and the
    /// attribute), `line` places it in `file` (the main file or one it
    /// includes, or an MJCF's default class the value comes from; a URDF's
    /// `<robot>` line for the robot as a whole), and `column` too for
    /// malformed XML.
    #[error("{file}:{line}{}: {message}", column.map_or(String::new(), |c| format!(":{c}")))]
    Invalid {
        /// The file, as named.
        file: String,
        /// 1-based line of the element at fault.
        line: usize,
        /// 1-based column, for malformed XML.
        column: Option<usize>,
        /// What is wrong, naming the element.
        message: String,
    },
    /// An import option does not fit the description (a URDF's
    /// `joint_order`, `frames` or `gravity`; an MJCF's `frames`, `gravity`
    /// or `velocity`).
    #[error("{file}: {option}: {message}")]
    Option {
        /// The file the option was given for.
        file: String,
        /// The option's name.
        option: &'static str,
        /// Why it does not fit.
        message: String,
    },
}
