//! A URDF's elements as written, each with its line, so that every refusal
//! names one. urdf-rs reads a reordered copy of the text and reports many
//! errors without a position (a negative velocity, a missing field, an
//! empty `<geometry>`); the importer places those from this outline.
//!
//! The outline is read first, by xml-rs, which also refuses malformed XML
//! with its line and column and elements nested too deep for urdf-rs's
//! recursive walk.

use serde::de::DeserializeOwned;
use xml_rs::common::Position;
use xml_rs::reader::{ParserConfig, XmlEvent};

/// The deepest nesting read: a URDF needs five levels, and deeper input
/// would only exhaust the stack of urdf-rs's recursive reader.
const MAX_DEPTH: usize = 32;

/// The most elements read: a robot at the frame limit needs some tens of
/// thousands, and each costs memory here and in urdf-rs's tree.
const MAX_ELEMENTS: usize = 1_000_000;

/// One element: its name (without a namespace prefix), attributes, place
/// and children.
pub(crate) struct Element {
    pub name: String,
    pub attributes: Vec<(String, String)>,
    pub line: usize,
    pub parent: Option<usize>,
    pub children: Vec<usize>,
    /// Its character data, joined.
    pub text: String,
}

impl Element {
    pub fn attribute(&self, key: &str) -> Option<&str> {
        self.attributes.iter().find(|(k, _)| k == key).map(|(_, v)| v.as_str())
    }
}

/// Every element of a well-formed document, in document order; the root first.
pub(crate) struct Outline {
    elements: Vec<Element>,
}

/// Malformed XML: the message, and where (1-based).
pub(crate) struct XmlError {
    pub line: usize,
    pub column: usize,
    pub message: String,
    /// Refused for its size (nesting, elements), not its syntax.
    pub too_large: bool,
}

impl Outline {
    pub fn parse(src: &str) -> Result<Outline, XmlError> {
        let mut reader = ParserConfig::new().ignore_comments(true).create_reader(src.as_bytes());
        let mut elements: Vec<Element> = Vec::new();
        let mut open: Vec<usize> = Vec::new();
        loop {
            let event = reader.next().map_err(|e| {
                let at = e.position();
                XmlError {
                    line: at.row as usize + 1,
                    column: at.column as usize + 1,
                    message: in_words(e.msg()),
                    too_large: false,
                }
            })?;
            let at = reader.position();
            match event {
                XmlEvent::StartElement { name, attributes, .. } => {
                    if open.len() >= MAX_DEPTH || elements.len() >= MAX_ELEMENTS {
                        let message = if open.len() >= MAX_DEPTH {
                            format!("elements nested more than {MAX_DEPTH} deep")
                        } else {
                            format!("more than {MAX_ELEMENTS} elements")
                        };
                        let (line, column) = (at.row as usize + 1, at.column as usize + 1);
                        return Err(XmlError { line, column, message, too_large: true });
                    }
                    let index = elements.len();
                    let parent = open.last().copied();
                    if let Some(p) = parent {
                        elements[p].children.push(index);
                    }
                    elements.push(Element {
                        name: name.local_name,
                        attributes: attributes.into_iter().map(|a| (a.name.local_name, a.value)).collect(),
                        line: at.row as usize + 1,
                        parent,
                        children: Vec::new(),
                        text: String::new(),
                    });
                    open.push(index);
                }
                XmlEvent::EndElement { .. } => {
                    open.pop();
                }
                XmlEvent::Characters(text) | XmlEvent::CData(text) => {
                    if let Some(&top) = open.last() {
                        elements[top].text.push_str(&text);
                    }
                }
                XmlEvent::EndDocument => break,
                _ => {}
            }
        }
        Ok(Outline { elements })
    }

    /// No element: for errors placed by urdf-rs's own reader.
    pub fn empty() -> Outline {
        Outline { elements: Vec::new() }
    }

    /// The line of the root element (`<robot>`), for errors of the whole robot.
    pub fn root_line(&self) -> usize {
        self.elements.first().map_or(1, |e| e.line)
    }

    /// The `<tag name="name">` directly inside the root: a `<joint>` of a
    /// `<transmission>` is not the robot's joint.
    pub fn top(&self, tag: &str, name: &str) -> Option<&Element> {
        let root = self.elements.first()?;
        root.children.iter().map(|&i| &self.elements[i]).find(|e| e.name == tag && e.attribute("name") == Some(name))
    }

    /// The `k`-th `<tag>` directly inside `parent` (0-based).
    pub fn child(&self, parent: &Element, tag: &str, k: usize) -> Option<&Element> {
        parent.children.iter().map(|&i| &self.elements[i]).filter(|e| e.name == tag).nth(k)
    }

    /// Every element, in document order; the root first.
    pub fn elements(&self) -> &[Element] {
        &self.elements
    }

    /// The line of the element urdf-rs's `message` is about: the element its
    /// wording names, else the deepest element that, read alone, gives the
    /// same message; else the root's.
    pub fn locate(&self, message: &str) -> usize {
        self.named_by(message).or_else(|| self.reproducing(0, message)).unwrap_or_else(|| self.root_line())
    }

    /// The elements urdf-rs's own checks name in their wording.
    fn named_by(&self, message: &str) -> Option<usize> {
        // "joint [j1]: velocity value (-1) is negative": the joint's <limit>.
        if let Some(rest) = message.strip_prefix("joint [") {
            let joint = self.top("joint", rest.split("]: ").next()?)?;
            let limit = joint.children.iter().map(|&i| &self.elements[i]).find(|e| e.name == "limit");
            return Some(limit.unwrap_or(joint).line);
        }
        let first = |pred: &dyn Fn(&Element) -> bool| self.elements.iter().find(|e| pred(e)).map(|e| e.line);
        if message.starts_with("Both rpy and quat_xyzw") {
            return first(&|e| {
                e.name == "origin" && e.attribute("rpy").is_some() && e.attribute("quat_xyzw").is_some()
            });
        }
        // "... values: [1 1]": the value as written.
        let value = message.rsplit_once(": [").and_then(|(_, v)| v.strip_suffix(']'));
        if message.starts_with("quat_xyzw must be") {
            return first(&|e| e.name == "origin" && e.attribute("quat_xyzw") == value);
        }
        // "Box size must be positive finite values: [1 -1 1]".
        let (shape, rest) = message.split_once(' ')?;
        if rest.contains("must be positive finite values") {
            let (shape, attribute) = (shape.to_lowercase(), rest.split(' ').next()?);
            return first(&|e| e.name == shape && e.attribute(attribute) == value);
        }
        None
    }

    /// The deepest element under `index` (or itself) that gives `message`
    /// when urdf-rs's types read it alone.
    fn reproducing(&self, index: usize, message: &str) -> Option<usize> {
        let e = &self.elements[index];
        e.children.iter().find_map(|&c| self.reproducing(c, message)).or_else(|| {
            let parent = e.parent.map(|p| self.elements[p].name.as_str());
            reads_alone_as(parent, &e.name, &self.xml(index)).is_some_and(|m| m == message).then_some(e.line)
        })
    }

    /// Element `index` as XML text, children in the order urdf-rs gives
    /// them (a link's inertial and visuals, then its collisions).
    fn xml(&self, index: usize) -> String {
        let e = &self.elements[index];
        let mut out = format!("<{}", e.name);
        for (k, v) in &e.attributes {
            out.push_str(&format!(" {k}=\"{}\"", escape(v)));
        }
        out.push('>');
        out.push_str(&escape(&e.text));
        let children = e.children.iter().map(|&c| (c, self.elements[c].name.as_str()));
        let ordered: Vec<usize> = if e.name == "link" {
            let first = children.clone().filter(|(_, n)| *n == "visual" || *n == "inertial");
            first.chain(children.filter(|(_, n)| *n == "collision")).map(|(c, _)| c).collect()
        } else {
            children.map(|(c, _)| c).collect()
        };
        for c in ordered {
            out.push_str(&self.xml(c));
        }
        out.push_str(&format!("</{}>", e.name));
        out
    }
}

/// What urdf-rs's type for `<name>` inside `<parent>` says of `xml`, when
/// it refuses it; `None` when it reads, or the element has no type.
fn reads_alone_as(parent: Option<&str>, name: &str, xml: &str) -> Option<String> {
    use urdf_rs as u;
    fn error<T: DeserializeOwned>(xml: &str) -> Option<String> {
        serde_xml_rs::from_str::<T>(xml).err().map(|e| e.to_string())
    }
    match (parent?, name) {
        ("robot", "link") => error::<u::Link>(xml),
        ("robot", "joint") => error::<u::Joint>(xml),
        ("robot" | "visual", "material") => error::<u::Material>(xml),
        ("joint", "limit") => error::<u::JointLimit>(xml),
        ("joint" | "inertial" | "visual" | "collision", "origin") => error::<u::Pose>(xml),
        ("joint", "axis") => error::<u::Axis>(xml),
        ("joint", "parent" | "child") => error::<u::LinkName>(xml),
        ("joint", "mimic") => error::<u::Mimic>(xml),
        ("joint", "dynamics") => error::<u::Dynamics>(xml),
        ("joint", "calibration") => error::<u::Calibration>(xml),
        ("joint", "safety_controller") => error::<u::SafetyController>(xml),
        ("link", "inertial") => error::<u::Inertial>(xml),
        ("link", "visual") => error::<u::Visual>(xml),
        ("link", "collision") => error::<u::Collision>(xml),
        ("inertial", "mass") => error::<u::Mass>(xml),
        ("inertial", "inertia") => error::<u::Inertia>(xml),
        ("visual" | "collision", "geometry") => error::<u::Geometry>(xml),
        ("material", "color") => error::<u::Color>(xml),
        ("material", "texture") => error::<u::Texture>(xml),
        _ => None,
    }
}

/// xml-rs's wording on one line, with an unclosed element said plainly.
fn in_words(message: &str) -> String {
    match message.strip_prefix("Unexpected closing tag: ").and_then(|m| m.split_once(" != ")) {
        Some((closing, open)) => format!("</{closing}> where </{open}> was expected (<{open}> is not closed)"),
        None => message.split_whitespace().collect::<Vec<_>>().join(" "),
    }
}

fn escape(s: &str) -> String {
    s.replace('&', "&amp;").replace('<', "&lt;").replace('>', "&gt;").replace('"', "&quot;")
}
