//! What the commands print: standard output through one buffer, the
//! one-line error, and numbers as text and JSON.

use std::fmt;
use std::io::{self, BufWriter, Write};

use serde_json::{json, Value};

/// Bad input: printed as one line, exit status 2.
pub struct Bad(pub String);

impl<E: std::fmt::Display> From<E> for Bad {
    fn from(e: E) -> Self {
        Bad(e.to_string())
    }
}

/// Standard output through one buffer. The first write error is kept and
/// every later write skipped, so a long output fails once and says so once,
/// at the end, in `finish`.
pub struct Output {
    buffer: BufWriter<io::Stdout>,
    error: Option<io::Error>,
}

/// A line of text on standard output.
macro_rules! say {
    ($stdout:expr, $($arg:tt)*) => { $stdout.line(format_args!($($arg)*)) };
}

impl Output {
    pub fn new() -> Self {
        Self { buffer: BufWriter::with_capacity(1 << 16, io::stdout()), error: None }
    }

    pub fn line(&mut self, args: fmt::Arguments<'_>) {
        let _ = self.write_fmt(args).and_then(|()| self.write_all(b"\n"));
    }

    pub fn text(&mut self, text: &str) {
        let _ = self.write_all(text.as_bytes());
    }

    /// `v` pretty-printed, written as it is serialised rather than built as
    /// one string first.
    pub fn json(&mut self, v: &Value) {
        let _ =
            serde_json::to_writer_pretty(&mut *self, v).map_err(io::Error::from).and_then(|()| self.write_all(b"\n"));
    }

    /// Writes what is buffered, before a long computation whose report it is.
    pub fn show(&mut self) {
        let _ = self.flush();
    }

    /// The reader has gone: a command whose product is this output can stop.
    pub fn closed(&self) -> bool {
        self.error.as_ref().is_some_and(|e| e.kind() == io::ErrorKind::BrokenPipe)
    }

    /// Flushes; the write error to report, if any (a closed pipe is none).
    pub fn finish(mut self) -> Option<io::Error> {
        let _ = self.flush();
        self.error.filter(|e| e.kind() != io::ErrorKind::BrokenPipe)
    }
}

impl Output {
    /// `op` on the buffer unless an earlier write failed; its error is kept.
    pub fn guarded<T>(&mut self, op: impl FnOnce(&mut BufWriter<io::Stdout>) -> io::Result<T>) -> io::Result<T> {
        if let Some(e) = &self.error {
            return Err(e.kind().into());
        }
        op(&mut self.buffer).inspect_err(|e| self.error = Some(io::Error::new(e.kind(), e.to_string())))
    }
}

impl Write for Output {
    fn write(&mut self, buf: &[u8]) -> io::Result<usize> {
        self.guarded(|b| b.write(buf))
    }

    fn flush(&mut self) -> io::Result<()> {
        self.guarded(BufWriter::flush)
    }
}

/// One line on standard error. A standard error that cannot be written is
/// ignored: there is nowhere left to say so.
pub fn complain(args: fmt::Arguments<'_>) {
    let _ = writeln!(io::stderr().lock(), "trident: {args}");
}

/// A number for JSON: `null` when it is not finite.
pub fn finite_or_null(x: f64) -> Value {
    if x.is_finite() {
        json!(x)
    } else {
        Value::Null
    }
}

/// A number in text as JSON has it: `null` when it is not finite.
pub fn number(x: f64) -> String {
    if x.is_finite() {
        format!("{x:.3e}")
    } else {
        "null".into()
    }
}

/// Numbers comma-separated, as `--q` takes them.
pub fn join(v: &[f64]) -> String {
    v.iter().map(|x| format!("{x:.6}")).collect::<Vec<_>>().join(",")
}
