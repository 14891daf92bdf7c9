//! SRDF, the semantic description MoveIt's setup assistant writes beside a
//! URDF: of it trident reads only the pairs of links that never collide,
//! `<disable_collisions link1="a" link2="b" reason="Adjacent"/>`.
//!
//! Groups, end effectors, virtual and passive joints and group states are
//! not used. `<enable_collisions>` and `<disable_default_collisions>` (which
//! change what the disabled pairs mean) are refused rather than ignored.
//! Every refusal names the file and the line of the element at fault.

use std::path::Path;

use super::input::read_text;
use super::urdf_outline::Outline;

/// An SRDF that could not be read, or that does not fit the robot (it
/// gives no import option, so never [`Option`](super::DescriptionError::Option)).
pub type SrdfError = super::description::DescriptionError;

/// Two links declared never to collide.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct DisabledPair {
    /// `link1`.
    pub link1: String,
    /// `link2`.
    pub link2: String,
    /// The line of its `<disable_collisions>`.
    pub line: usize,
}

/// Reads the SRDF at `path` (at most `file_bytes` long) and checks that each
/// disabled pair names two of `links`.
pub fn load_srdf(path: &Path, file_bytes: u64, links: &[&str]) -> Result<Vec<DisabledPair>, SrdfError> {
    let file = path.display().to_string();
    let src = read_text(path, file_bytes).map_err(|source| SrdfError::Io { file: file.clone(), source })?;
    parse_srdf(&src, path, links)
}

/// [`load_srdf`] on the SRDF's text; `path` names it in errors.
pub fn parse_srdf(src: &str, path: &Path, links: &[&str]) -> Result<Vec<DisabledPair>, SrdfError> {
    let file = path.display().to_string();
    let outline = Outline::parse(src).map_err(|e| SrdfError::Invalid {
        file: file.clone(),
        line: e.line,
        column: Some(e.column),
        message: format!("malformed SRDF: {}", e.message),
    })?;
    let fail = |line: usize, message: String| SrdfError::Invalid { file: file.clone(), line, column: None, message };
    let elements = outline.elements();
    let Some(root) = elements.first().filter(|e| e.name == "robot") else {
        let line = elements.first().map_or(1, |e| e.line);
        return Err(fail(line, "an SRDF's root element is <robot>".into()));
    };
    let mut pairs = Vec::new();
    for e in root.children.iter().map(|&i| &elements[i]) {
        match e.name.as_str() {
            "disable_collisions" => {
                let link = |key: &str| {
                    let name = e.attribute(key).ok_or_else(|| {
                        fail(e.line, format!("<disable_collisions> needs `{key}`, the name of a link"))
                    })?;
                    if !links.contains(&name) {
                        let message = format!(
                            "<disable_collisions> {key}: unknown link `{name}`; links are {}",
                            links.join(", ")
                        );
                        return Err(fail(e.line, message));
                    }
                    Ok(name.to_string())
                };
                pairs.push(DisabledPair { link1: link("link1")?, link2: link("link2")?, line: e.line });
            }
            tag @ ("enable_collisions" | "disable_default_collisions") => {
                let message = format!(
                    "<{tag}> is not supported: trident reads only <disable_collisions> pairs; \
                     list the pairs that never collide instead"
                );
                return Err(fail(e.line, message));
            }
            _ => {}
        }
    }
    Ok(pairs)
}
