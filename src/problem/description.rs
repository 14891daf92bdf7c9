//! Why a robot description could not be read or imported: a URDF, an MJCF
//! (and the files it includes) or an SRDF. One error for the three formats,
//! every refusal at its file and line; each format names it after itself
//! ([`UrdfError`](super::UrdfError), [`MjcfError`](super::mjcf::MjcfError),
//! [`SrdfError`](super::srdf::SrdfError)).

use std::borrow::Cow;

use thiserror::Error;

/// A robot description that could not be read or imported.
#[derive(Debug, Error)]
pub enum DescriptionError {
    /// The file could not be read.
    #[error("{}: cannot read: {source}", one_line(file))]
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
    #[error("{}:{line}{}: {}", one_line(file), column.map_or(String::new(), |c| format!(":{c}")), one_line(message))]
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
    #[error("{}: {option}: {}", one_line(file), one_line(message))]
    Option {
        /// The file the option was given for.
        file: String,
        /// The option's name.
        option: &'static str,
        /// Why it does not fit.
        message: String,
    },
}

/// `text` on one line: a refusal is one line of a log, even when it quotes
/// a value or a name that spans several (the white space around each line
/// break becomes one space).
pub(crate) fn one_line(text: &str) -> Cow<'_, str> {
    if !text.contains(['\n', '\r']) {
        return text.into();
    }
    let lines: Vec<&str> = text.split(['\n', '\r']).map(str::trim).filter(|l| !l.is_empty()).collect();
    lines.join(" ").into()
}
