//! The URDF importer on any text: every refusal is one line that names the
//! file and a line (`robot.urdf:12: ...`), and nothing panics or overflows
//! the stack.
#![no_main]

use libfuzzer_sys::fuzz_target;
use trident::{parse_urdf, UrdfOptions};

fuzz_target!(|data: &[u8]| {
    let Ok(src) = std::str::from_utf8(data) else { return };
    if let Err(e) = parse_urdf(src, "robot.urdf".as_ref(), &UrdfOptions::default()) {
        let message = e.to_string();
        assert!(!message.contains('\n'), "a refusal in more than one line: {message:?}");
        let line = message.strip_prefix("robot.urdf:").and_then(|rest| rest.split(':').next());
        assert!(line.is_some_and(|l| l.parse::<usize>().is_ok()), "a refusal without a line: {message:?}");
    }
});
