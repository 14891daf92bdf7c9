//! An MJCF document as MuJoCo's compiler reads it: one element tree with
//! every `<include>` replaced by the children of the file it names, each
//! element remembering its file and line; the `<compiler>` settings; and
//! the `<default>` classes an element's attributes fall back on.
//!
//! - **Includes** are read relative to the main file's folder, as MuJoCo
//!   reads them (an include inside an included file too), each file once
//!   (as MuJoCo refuses a second include of one), at most [`MAX_INCLUDES`]
//!   deep; the included file's root must be `<mujoco>`.
//! - **Defaults**: the top `<default>` is class `main`; a nested
//!   `<default class="c">` inherits its parent's values. An element takes
//!   its own attribute, else its class's (its `class`, else the `childclass`
//!   of the nearest body or frame around it that has one, else `main`),
//!   walking up the classes.

use std::collections::HashMap;
use std::path::{Path, PathBuf};

use super::MjcfError;
use crate::problem::input::{read_text, InputLimits};
use crate::problem::urdf_outline::Outline;

/// How deep includes may nest.
pub(super) const MAX_INCLUDES: usize = 8;

/// One element, includes expanded.
#[derive(Clone, Debug)]
pub(super) struct Node {
    pub name: String,
    pub attributes: Vec<(String, String)>,
    /// Index into [`Document::files`].
    pub file: usize,
    pub line: usize,
    pub children: Vec<Node>,
}

impl Node {
    pub fn attribute(&self, key: &str) -> Option<&str> {
        self.attributes.iter().find(|(k, _)| k == key).map(|(_, v)| v.as_str())
    }

    /// The children called `tag`, in order.
    pub fn all<'a>(&'a self, tag: &'a str) -> impl Iterator<Item = &'a Node> + 'a {
        self.children.iter().filter(move |c| c.name == tag)
    }

    /// `<tag name="...">` as written, for messages.
    pub fn label(&self) -> String {
        match self.attribute("name") {
            Some(name) => format!("<{} name=\"{name}\">", self.name),
            None => format!("<{}>", self.name),
        }
    }
}

/// Angles in the file: MuJoCo's default is degrees.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(super) enum Angle {
    Degree,
    Radian,
}

/// When a body's inertia comes from its geoms.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(super) enum FromGeom {
    /// Never: a body without `<inertial>` is massless.
    False,
    /// Always, replacing `<inertial>`.
    True,
    /// Only for a body without `<inertial>` (MuJoCo's default).
    Auto,
}

/// The `<compiler>` settings trident uses.
#[derive(Clone, Debug)]
pub(super) struct Compiler {
    pub angle: Angle,
    /// Three of `xyzXYZ`: lowercase about the rotating axes, uppercase about the fixed ones.
    pub eulerseq: [u8; 3],
    pub autolimits: bool,
    pub inertiafromgeom: FromGeom,
    /// The geom groups whose geoms give a body's inertia, inclusive.
    pub inertiagrouprange: [i64; 2],
}

impl Default for Compiler {
    fn default() -> Self {
        Compiler {
            angle: Angle::Degree,
            eulerseq: *b"xyz",
            autolimits: true,
            inertiafromgeom: FromGeom::Auto,
            inertiagrouprange: [0, 5],
        }
    }
}

impl Compiler {
    /// An angle as written, in radians.
    pub fn radians(&self, value: f64) -> f64 {
        match self.angle {
            Angle::Degree => value.to_radians(),
            Angle::Radian => value,
        }
    }
}

/// One default class: its parent and its elements' attributes.
#[derive(Debug)]
struct Class {
    parent: Option<String>,
    /// The class's `<joint>`, `<geom>`, `<site>`, ... as written.
    elements: Vec<Node>,
}

/// A value and where it is written: on the element or in a default class.
pub(super) struct Value<'a> {
    pub text: &'a str,
    pub file: usize,
    pub line: usize,
}

/// The parsed document.
pub(super) struct Document {
    /// The files read, as named in errors: the main file first.
    pub files: Vec<String>,
    /// The `<mujoco>` element, includes expanded.
    pub root: Node,
    pub compiler: Compiler,
    classes: HashMap<String, Class>,
}

impl Document {
    /// Reads `path` and the files it includes, each within `limits.file_bytes`.
    pub fn load(path: &Path, limits: &InputLimits) -> Result<Document, MjcfError> {
        let mut files = Vec::new();
        let dir = path.parent().map_or_else(|| PathBuf::from("."), Path::to_path_buf);
        let root = read_file(path, &dir, &mut files, 0, None, limits)?;
        let mut doc = Document { files, root, compiler: Compiler::default(), classes: HashMap::new() };
        doc.read_compiler()?;
        doc.read_defaults()?;
        Ok(doc)
    }

    /// An error at `node`.
    pub fn error(&self, node: &Node, message: String) -> MjcfError {
        self.error_at(node.file, node.line, message)
    }

    pub fn error_at(&self, file: usize, line: usize, message: String) -> MjcfError {
        MjcfError::Invalid { file: self.files[file].clone(), line, column: None, message }
    }

    /// The `key` of `node` (of tag `node.name`), falling back on `class`'s defaults.
    pub fn value<'a>(&'a self, node: &'a Node, class: &str, key: &str) -> Option<Value<'a>> {
        if let Some(text) = node.attribute(key) {
            return Some(Value { text, file: node.file, line: node.line });
        }
        let mut at = Some(class);
        while let Some(name) = at {
            let class = self.classes.get(name)?;
            if let Some(e) = class.elements.iter().find(|e| e.name == node.name) {
                if let Some(text) = e.attribute(key) {
                    return Some(Value { text, file: e.file, line: e.line });
                }
            }
            at = class.parent.as_deref();
        }
        None
    }

    /// The class `node` takes its defaults from: its `class`, else `inherited`.
    pub fn class_of<'a>(&self, node: &'a Node, inherited: &'a str) -> Result<&'a str, MjcfError> {
        match node.attribute("class") {
            Some(c) => self.known_class(node, "class", c),
            None => Ok(inherited),
        }
    }

    /// The class `childclass` of a body or frame names, checked; else `inherited`.
    pub fn childclass<'a>(&self, node: &'a Node, inherited: &'a str) -> Result<&'a str, MjcfError> {
        match node.attribute("childclass") {
            Some(c) => self.known_class(node, "childclass", c),
            None => Ok(inherited),
        }
    }

    fn known_class<'a>(&self, node: &Node, key: &str, class: &'a str) -> Result<&'a str, MjcfError> {
        if self.classes.contains_key(class) {
            return Ok(class);
        }
        let mut known: Vec<&str> = self.classes.keys().map(String::as_str).collect();
        known.sort_unstable();
        let message =
            format!("{} {key}=\"{class}\": no such default class; classes are {}", node.label(), known.join(", "));
        Err(self.error(node, message))
    }

    /// Every `<compiler>`, later ones overriding earlier ones.
    fn read_compiler(&mut self) -> Result<(), MjcfError> {
        let mut c = Compiler::default();
        for node in self.root.all("compiler") {
            let fail =
                |key: &str, value: &str, why: &str| self.error(node, format!("<compiler> {key}=\"{value}\": {why}"));
            for (key, value) in &node.attributes {
                match key.as_str() {
                    "angle" => {
                        c.angle = match value.as_str() {
                            "degree" => Angle::Degree,
                            "radian" => Angle::Radian,
                            _ => return Err(fail(key, value, "expected `degree` or `radian`")),
                        }
                    }
                    "eulerseq" => {
                        let bytes = value.as_bytes();
                        if bytes.len() != 3 || !bytes.iter().all(|b| b"xyzXYZ".contains(b)) {
                            return Err(fail(key, value, "expected three of x, y, z, X, Y, Z"));
                        }
                        c.eulerseq = [bytes[0], bytes[1], bytes[2]];
                    }
                    "autolimits" => {
                        c.autolimits = boolean(value).ok_or_else(|| fail(key, value, "expected `true` or `false`"))?
                    }
                    "inertiafromgeom" => {
                        c.inertiafromgeom = match value.as_str() {
                            "false" => FromGeom::False,
                            "true" => FromGeom::True,
                            "auto" => FromGeom::Auto,
                            _ => return Err(fail(key, value, "expected `false`, `true` or `auto`")),
                        }
                    }
                    "inertiagrouprange" => {
                        let groups: Vec<i64> = value
                            .split_whitespace()
                            .map(str::parse)
                            .collect::<Result<_, _>>()
                            .map_err(|_| fail(key, value, "expected two integers"))?;
                        let [lo, hi] = groups[..] else { return Err(fail(key, value, "expected two integers")) };
                        c.inertiagrouprange = [lo, hi];
                    }
                    "coordinate" if value != "local" => {
                        return Err(fail(
                            key,
                            value,
                            "global coordinates are not supported (MuJoCo dropped them); use `local`",
                        ))
                    }
                    "balanceinertia" | "fitaabb" if boolean(value) == Some(true) => {
                        return Err(fail(key, value, "not supported: it changes the inertias trident reads"))
                    }
                    "settotalmass" | "boundmass" | "boundinertia"
                        if value.trim().parse::<f64>().is_ok_and(|v| v > 0.0) =>
                    {
                        return Err(fail(
                            key,
                            value,
                            "not supported: it changes the inertias trident reads; give the masses",
                        ))
                    }
                    // Meshes, textures and the compiler's other switches leave kinematics and inertias alone.
                    _ => {}
                }
            }
        }
        self.compiler = c;
        Ok(())
    }

    /// The classes of every top-level `<default>` (class `main`) and those nested in it.
    fn read_defaults(&mut self) -> Result<(), MjcfError> {
        let mut classes: HashMap<String, Class> = HashMap::new();
        classes.insert("main".into(), Class { parent: None, elements: Vec::new() });
        let mut pending: Vec<(&Node, Option<String>)> = self.root.all("default").map(|d| (d, None)).collect();
        while let Some((node, parent)) = pending.pop() {
            let name = match (node.attribute("class"), &parent) {
                (Some(c), _) => c.to_string(),
                (None, None) => "main".to_string(),
                (None, Some(_)) => return Err(self.error(node, "a nested <default> needs a `class`".into())),
            };
            let elements: Vec<Node> = node.children.iter().filter(|c| c.name != "default").cloned().collect();
            match classes.get_mut(&name) {
                // The top-level `<default>` (or `<default class="main">`) fills class main.
                Some(main) if name == "main" && parent.is_none() => main.elements.extend(elements),
                Some(_) => {
                    return Err(self.error(node, format!("<default class=\"{name}\">: the class is defined twice")))
                }
                None => {
                    classes.insert(
                        name.clone(),
                        Class { parent: Some(parent.unwrap_or_else(|| "main".into())), elements },
                    );
                }
            }
            pending.extend(node.all("default").map(|d| (d, Some(name.clone()))));
        }
        self.classes = classes;
        Ok(())
    }
}

pub(super) fn boolean(value: &str) -> Option<bool> {
    match value {
        "true" => Some(true),
        "false" => Some(false),
        _ => None,
    }
}

/// The file at `path` as a tree of nodes: the root `<mujoco>`, with includes
/// expanded relative to `dir`, the main file's folder.
fn read_file(
    path: &Path,
    dir: &Path,
    files: &mut Vec<String>,
    depth: usize,
    included_at: Option<(usize, usize)>,
    limits: &InputLimits,
) -> Result<Node, MjcfError> {
    let name = path.display().to_string();
    let src = read_text(path, limits.file_bytes).map_err(|source| match included_at {
        None => MjcfError::Io { file: name.clone(), source },
        Some((file, line)) => MjcfError::Invalid {
            file: files[file].clone(),
            line,
            column: None,
            message: format!("<include file=\"{name}\">: cannot read: {source}"),
        },
    })?;
    let file = files.len();
    files.push(name.clone());
    let outline = Outline::parse(&src).map_err(|e| MjcfError::Invalid {
        file: name.clone(),
        line: e.line,
        column: Some(e.column),
        message: format!("malformed MJCF: {}", e.message),
    })?;
    let elements = outline.elements();
    let Some(root) = elements.first() else {
        return Err(MjcfError::Invalid { file: name, line: 1, column: None, message: "no root element".into() });
    };
    if root.name != "mujoco" {
        let hint = if root.name == "robot" { " (a URDF? name it *.urdf)" } else { "" };
        let message = format!("the root element is <{}>, where MJCF has <mujoco>{hint}", root.name);
        return Err(MjcfError::Invalid { file: name, line: root.line, column: None, message });
    }
    let mut reader = Reader { outline: &outline, file, dir, depth, limits };
    let mut nodes = reader.node(0, files)?;
    Ok(nodes.pop().expect("the root is not an include"))
}

struct Reader<'a> {
    outline: &'a Outline,
    file: usize,
    dir: &'a Path,
    depth: usize,
    limits: &'a InputLimits,
}

impl Reader<'_> {
    /// Element `index` as nodes: itself, or for an `<include>` the children
    /// of the file it names.
    fn node(&mut self, index: usize, files: &mut Vec<String>) -> Result<Vec<Node>, MjcfError> {
        let e = &self.outline.elements()[index];
        let fail = |files: &Vec<String>, message: String| MjcfError::Invalid {
            file: files[self.file].clone(),
            line: e.line,
            column: None,
            message,
        };
        if e.name == "include" && index > 0 {
            let Some(name) = e.attribute("file") else {
                return Err(fail(files, "<include> needs a `file`".into()));
            };
            if self.depth >= MAX_INCLUDES {
                return Err(fail(
                    files,
                    format!("<include file=\"{name}\">: more than {MAX_INCLUDES} nested includes"),
                ));
            }
            let path = self.dir.join(name);
            // MuJoCo reads each file once: no cycle, and no file read again and again.
            let same = |f: &String| match (std::fs::canonicalize(f), std::fs::canonicalize(&path)) {
                (Ok(a), Ok(b)) => a == b,
                _ => Path::new(f) == path,
            };
            if files.iter().any(same) {
                let message =
                    format!("<include file=\"{name}\">: the file is already included (MuJoCo includes a file once)");
                return Err(fail(files, message));
            }
            let root = read_file(&path, self.dir, files, self.depth + 1, Some((self.file, e.line)), self.limits)?;
            return Ok(root.children);
        }
        let mut children = Vec::with_capacity(e.children.len());
        for &c in &e.children {
            children.extend(self.node(c, files)?);
        }
        Ok(vec![Node {
            name: e.name.clone(),
            attributes: e.attributes.clone(),
            file: self.file,
            line: e.line,
            children,
        }])
    }
}
