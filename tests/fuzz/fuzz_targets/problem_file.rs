//! The problem-file parser on any text, its includes resolved beside the
//! bundled problems (so `include = "trinal16.toml"` and `urdf =
//! "trinal16.urdf"` read real files): it refuses or accepts, in one line
//! that names the file, and never panics.
#![no_main]

use libfuzzer_sys::fuzz_target;

const AT: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/../../problems/fuzzed.toml");

fuzz_target!(|data: &[u8]| {
    let Ok(src) = std::str::from_utf8(data) else { return };
    if let Err(e) = trident::parse_problem(src, AT.as_ref()) {
        let message = e.to_string();
        assert!(!message.contains('\n'), "a refusal in more than one line: {message:?}");
        assert!(message.starts_with(AT) || message.contains(".toml") || message.contains(".urdf"), "{message}");
    }
});
